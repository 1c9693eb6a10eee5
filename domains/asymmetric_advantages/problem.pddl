; Overcooked-AI layout asymmetric_advantages (9 wide x 5 high), generated
; by hrli.domains.overcooked_ai from asymmetric_advantages.layout; do not edit.
;
;        x=0 1 2 3 4 5 6 7 8
;   y=0    X X X X X X X X X
;   y=1    O . X S X O X . S
;   y=2    X . . . P . 1 . X
;   y=3    X 2 . . P . . . X
;   y=4    X X X D X D X X X
;
;   P pot; O onion dispenser; D dish dispenser; S serving station
;   X counter; the counters that hold items: none (the others are walls)
;   . floor; 1 the robot's start, 2 the human's

(define (problem asymmetric-advantages)
  (:domain overcooked)
  (:objects
    robot human - agent
    c11 c71 c12 c22 c32 c52 c62 c72 c13 c23 c33 c53 c63 c73 - cell
    pot42 pot43 - pot
    onion01 onion51 - onion-dispenser
    dish34 dish54 - dish-dispenser
    serve31 serve81 - serving
    o1 o2 o3 - num
    soup1 soup2 soup3 - soup)
  (:init
    ; walkable neighbours (both directions)
    (adjacent c12 c22) (adjacent c22 c12)
    (adjacent c22 c32) (adjacent c32 c22)
    (adjacent c52 c62) (adjacent c62 c52)
    (adjacent c62 c72) (adjacent c72 c62)
    (adjacent c13 c23) (adjacent c23 c13)
    (adjacent c23 c33) (adjacent c33 c23)
    (adjacent c53 c63) (adjacent c63 c53)
    (adjacent c63 c73) (adjacent c73 c63)
    (adjacent c11 c12) (adjacent c12 c11)
    (adjacent c71 c72) (adjacent c72 c71)
    (adjacent c12 c13) (adjacent c13 c12)
    (adjacent c22 c23) (adjacent c23 c22)
    (adjacent c32 c33) (adjacent c33 c32)
    (adjacent c52 c53) (adjacent c53 c52)
    (adjacent c62 c63) (adjacent c63 c62)
    (adjacent c72 c73) (adjacent c73 c72)
    ; stations and the floor cells from which each can be reached
    (next-to c32 pot42)
    (next-to c52 pot42)
    (next-to c33 pot43)
    (next-to c53 pot43)
    (next-to c11 onion01)
    (next-to c52 onion51)
    (next-to c33 dish34)
    (next-to c53 dish54)
    (next-to c32 serve31)
    (next-to c71 serve81)
    ; onion counts: a pot holds at most 3
    (first-num o1) (succ o1 o2) (succ o2 o3)
    (soup-size soup1 o1) (soup-size soup2 o2) (soup-size soup3 o3)
    ; dynamic state
    (at robot c62) (at human c13)
    (free c11) (free c71) (free c12) (free c22) (free c32) (free c52) (free c72) (free c23) (free c33) (free c53) (free c63) (free c73)
    (hand-empty robot) (hand-empty human)
    (pot-empty pot42) (pot-empty pot43)
    )
  (:goal (and)))
