; Overcooked-AI layout cramped_room (5 wide x 4 high), generated
; by hrli.domains.overcooked_ai from cramped_room.layout; do not edit.
;
;        x=0 1 2 3 4
;   y=0    X X P X X
;   y=1    O . . 2 O
;   y=2    X 1 . . X
;   y=3    X D X S X
;
;   P pot; O onion dispenser; D dish dispenser; S serving station
;   X counter; the counters that hold items: counter23 (the others are walls)
;   . floor; 1 the robot's start, 2 the human's

(define (problem cramped-room)
  (:domain overcooked)
  (:objects
    robot human - agent
    c11 c21 c31 c12 c22 c32 - cell
    pot20 - pot
    onion01 onion41 - onion-dispenser
    dish13 - dish-dispenser
    serve33 - serving
    counter23 - counter
    o1 o2 o3 - num
    soup1 soup2 soup3 - soup)
  (:init
    ; walkable neighbours (both directions)
    (adjacent c11 c21) (adjacent c21 c11)
    (adjacent c21 c31) (adjacent c31 c21)
    (adjacent c12 c22) (adjacent c22 c12)
    (adjacent c22 c32) (adjacent c32 c22)
    (adjacent c11 c12) (adjacent c12 c11)
    (adjacent c21 c22) (adjacent c22 c21)
    (adjacent c31 c32) (adjacent c32 c31)
    ; stations and the floor cells from which each can be reached
    (next-to c21 pot20)
    (next-to c11 onion01)
    (next-to c31 onion41)
    (next-to c12 dish13)
    (next-to c32 serve33)
    (next-to c22 counter23)
    ; onion counts: a pot holds at most 3
    (first-num o1) (succ o1 o2) (succ o2 o3)
    (soup-size soup1 o1) (soup-size soup2 o2) (soup-size soup3 o3)
    ; dynamic state
    (at robot c12) (at human c31)
    (free c11) (free c21) (free c22) (free c32)
    (hand-empty robot) (hand-empty human)
    (pot-empty pot20)
    (counter-empty counter23)
    )
  (:goal (and)))
