; Overcooked-AI layout coordination_ring (5 wide x 5 high), generated
; by hrli.domains.overcooked_ai from coordination_ring.layout; do not edit.
;
;        x=0 1 2 3 4
;   y=0    X X X P X
;   y=1    X . 1 . P
;   y=2    D 2 X . X
;   y=3    O . . . X
;   y=4    X O S X X
;
;   P pot; O onion dispenser; D dish dispenser; S serving station
;   X counter; the counters that hold items: none (the others are walls)
;   . floor; 1 the robot's start, 2 the human's

(define (problem coordination-ring)
  (:domain overcooked)
  (:objects
    robot human - agent
    c11 c21 c31 c12 c32 c13 c23 c33 - cell
    pot30 pot41 - pot
    onion03 onion14 - onion-dispenser
    dish02 - dish-dispenser
    serve24 - serving
    o1 o2 o3 - num
    soup1 soup2 soup3 - soup)
  (:init
    ; walkable neighbours (both directions)
    (adjacent c11 c21) (adjacent c21 c11)
    (adjacent c21 c31) (adjacent c31 c21)
    (adjacent c13 c23) (adjacent c23 c13)
    (adjacent c23 c33) (adjacent c33 c23)
    (adjacent c11 c12) (adjacent c12 c11)
    (adjacent c31 c32) (adjacent c32 c31)
    (adjacent c12 c13) (adjacent c13 c12)
    (adjacent c32 c33) (adjacent c33 c32)
    ; stations and the floor cells from which each can be reached
    (next-to c31 pot30)
    (next-to c31 pot41)
    (next-to c13 onion03)
    (next-to c13 onion14)
    (next-to c12 dish02)
    (next-to c23 serve24)
    ; onion counts: a pot holds at most 3
    (first-num o1) (succ o1 o2) (succ o2 o3)
    (soup-size soup1 o1) (soup-size soup2 o2) (soup-size soup3 o3)
    ; dynamic state
    (at robot c21) (at human c12)
    (free c11) (free c31) (free c32) (free c13) (free c23) (free c33)
    (hand-empty robot) (hand-empty human)
    (pot-empty pot30) (pot-empty pot41)
    )
  (:goal (and)))
