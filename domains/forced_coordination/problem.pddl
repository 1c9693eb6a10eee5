; Overcooked-AI layout forced_coordination (5 wide x 5 high), generated
; by hrli.domains.overcooked_ai from forced_coordination.layout; do not edit.
;
;        x=0 1 2 3 4
;   y=0    X X X P X
;   y=1    O . X 1 P
;   y=2    O 2 X . X
;   y=3    D . X . X
;   y=4    X X X S X
;
;   P pot; O onion dispenser; D dish dispenser; S serving station
;   X counter; the counters that hold items: counter22 (the others are walls)
;   . floor; 1 the robot's start, 2 the human's

(define (problem forced-coordination)
  (:domain overcooked)
  (:objects
    robot human - agent
    c11 c31 c12 c32 c13 c33 - cell
    pot30 pot41 - pot
    onion01 onion02 - onion-dispenser
    dish03 - dish-dispenser
    serve34 - serving
    counter22 - counter
    o1 o2 o3 - num
    soup1 soup2 soup3 - soup)
  (:init
    ; walkable neighbours (both directions)
    (adjacent c11 c12) (adjacent c12 c11)
    (adjacent c31 c32) (adjacent c32 c31)
    (adjacent c12 c13) (adjacent c13 c12)
    (adjacent c32 c33) (adjacent c33 c32)
    ; stations and the floor cells from which each can be reached
    (next-to c31 pot30)
    (next-to c31 pot41)
    (next-to c11 onion01)
    (next-to c12 onion02)
    (next-to c13 dish03)
    (next-to c33 serve34)
    (next-to c12 counter22)
    (next-to c32 counter22)
    ; onion counts: a pot holds at most 3
    (first-num o1) (succ o1 o2) (succ o2 o3)
    (soup-size soup1 o1) (soup-size soup2 o2) (soup-size soup3 o3)
    ; dynamic state
    (at robot c31) (at human c12)
    (free c11) (free c32) (free c13) (free c33)
    (hand-empty robot) (hand-empty human)
    (pot-empty pot30) (pot-empty pot41)
    (counter-empty counter22)
    )
  (:goal (and)))
