; Overcooked-AI layout counter_circuit (8 wide x 5 high), generated
; by hrli.domains.overcooked_ai from counter_circuit.layout; do not edit.
;
;        x=0 1 2 3 4 5 6 7
;   y=0    X X X P P X X X
;   y=1    X . . 2 . . . X
;   y=2    D . X X X X . S
;   y=3    X . . 1 . . . X
;   y=4    X X X O O X X X
;
;   P pot; O onion dispenser; D dish dispenser; S serving station
;   X counter; the counters that hold items: none (the others are walls)
;   pots left out of the model (walls here): pot40
;   . floor; 1 the robot's start, 2 the human's

(define (problem counter-circuit)
  (:domain overcooked)
  (:objects
    robot human - agent
    c11 c21 c31 c41 c51 c61 c12 c62 c13 c23 c33 c43 c53 c63 - cell
    pot30 - pot
    onion34 onion44 - onion-dispenser
    dish02 - dish-dispenser
    serve72 - serving
    o1 o2 o3 - num
    soup1 soup2 soup3 - soup)
  (:init
    ; walkable neighbours (both directions)
    (adjacent c11 c21) (adjacent c21 c11)
    (adjacent c21 c31) (adjacent c31 c21)
    (adjacent c31 c41) (adjacent c41 c31)
    (adjacent c41 c51) (adjacent c51 c41)
    (adjacent c51 c61) (adjacent c61 c51)
    (adjacent c13 c23) (adjacent c23 c13)
    (adjacent c23 c33) (adjacent c33 c23)
    (adjacent c33 c43) (adjacent c43 c33)
    (adjacent c43 c53) (adjacent c53 c43)
    (adjacent c53 c63) (adjacent c63 c53)
    (adjacent c11 c12) (adjacent c12 c11)
    (adjacent c61 c62) (adjacent c62 c61)
    (adjacent c12 c13) (adjacent c13 c12)
    (adjacent c62 c63) (adjacent c63 c62)
    ; stations and the floor cells from which each can be reached
    (next-to c31 pot30)
    (next-to c33 onion34)
    (next-to c43 onion44)
    (next-to c12 dish02)
    (next-to c62 serve72)
    ; onion counts: a pot holds at most 3
    (first-num o1) (succ o1 o2) (succ o2 o3)
    (soup-size soup1 o1) (soup-size soup2 o2) (soup-size soup3 o3)
    ; dynamic state
    (at robot c33) (at human c31)
    (free c11) (free c21) (free c41) (free c51) (free c61) (free c12) (free c62) (free c13) (free c23) (free c43) (free c53) (free c63)
    (hand-empty robot) (hand-empty human)
    (pot-empty pot30)
    )
  (:goal (and)))
