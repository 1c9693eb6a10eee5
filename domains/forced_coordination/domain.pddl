; Overcooked-AI, turn-based and symbolic (see README.md in this folder).
;
; Carroll et al., "On the Utility of Learning about Humans for Human-AI
; Coordination", NeurIPS 2019: two cooks share a kitchen, fetch onions, fill a
; pot, cook, plate the soup in a dish and serve it.  This domain keeps the
; kitchen's logic and drops its real-time aspects:
;   * one agent acts per step (the real game moves both cooks at once); the
;     turns are not a predicate here: hrli's game construction alternates the
;     players (docs/architecture.md section 3);
;   * no orientation: an interaction names the station it works on, which must
;     be next to the agent's cell (facing it is a free part of the action);
;   * a pot is ready as soon as it is started (no cooking timer);
;   * a soup of k onions, k = 1..3, is the recipe; the cook chooses k by
;     starting the pot (start-cooking), as in the current Overcooked-AI.
;   * items: onion, dish (constants) and soups (problem objects, one per size);
;     items are never thrown away, and a problem has at most a few counters.
;
; Both agents use the same schemas; the first parameter ?a says who acts, so a
; task file hands actions to players with patterns such as move(robot, ...).
;
; (delivered ?k) is the runtime's contract: true exactly in the state reached
; by a delivery of a k-onion soup, false after any other action.  Every action
; therefore deletes all delivered facts; deliver then adds one (PDDL applies
; deletes before adds).

(define (domain overcooked)
  (:requirements :strips :typing :conditional-effects)

  (:types
    agent cell station num item - object
    soup - item
    onion-dispenser dish-dispenser pot counter serving - station)

  (:constants onion dish - item)

  (:predicates
    ; static layout
    (adjacent ?from - cell ?to - cell)      ; walkable neighbours, both ways
    (next-to ?c - cell ?s - station)        ; station ?s borders floor cell ?c
    (succ ?k - num ?k2 - num)               ; k2 = k + 1 (pot capacity = last num in the chain)
    (first-num ?k - num)                    ; the count of one onion
    (soup-size ?s - soup ?k - num)          ; the soup object with k onions
    ; agents
    (at ?a - agent ?c - cell)
    (free ?c - cell)                        ; no agent stands on ?c
    (hand-empty ?a - agent)
    (holding ?a - agent ?i - item)
    ; pot: empty, or k onions waiting, or a ready soup of k onions
    (pot-empty ?p - pot)
    (pot-onions ?p - pot ?k - num)
    (pot-ready ?p - pot ?k - num)
    ; counter: empty or holding one item
    (counter-empty ?c - counter)
    (counter-holds ?c - counter ?i - item)
    ; the delivery record (see the header)
    (delivered ?k - num))

  (:action move
    :parameters (?a - agent ?from - cell ?to - cell)
    :precondition (and (at ?a ?from) (adjacent ?from ?to) (free ?to))
    :effect (and (not (at ?a ?from)) (at ?a ?to) (free ?from) (not (free ?to))
                 (forall (?n - num) (not (delivered ?n)))))

  (:action wait
    :parameters (?a - agent)
    :precondition (and)
    :effect (forall (?n - num) (not (delivered ?n))))

  (:action pick-onion
    :parameters (?a - agent ?c - cell ?d - onion-dispenser)
    :precondition (and (at ?a ?c) (next-to ?c ?d) (hand-empty ?a))
    :effect (and (not (hand-empty ?a)) (holding ?a onion)
                 (forall (?n - num) (not (delivered ?n)))))

  (:action take-dish
    :parameters (?a - agent ?c - cell ?d - dish-dispenser)
    :precondition (and (at ?a ?c) (next-to ?c ?d) (hand-empty ?a))
    :effect (and (not (hand-empty ?a)) (holding ?a dish)
                 (forall (?n - num) (not (delivered ?n)))))

  ; the first onion into an empty pot
  (:action put-onion
    :parameters (?a - agent ?c - cell ?p - pot ?k - num)
    :precondition (and (at ?a ?c) (next-to ?c ?p) (holding ?a onion)
                       (pot-empty ?p) (first-num ?k))
    :effect (and (not (holding ?a onion)) (hand-empty ?a)
                 (not (pot-empty ?p)) (pot-onions ?p ?k)
                 (forall (?n - num) (not (delivered ?n)))))

  ; one more onion into a pot with k onions that has not been started
  (:action add-onion
    :parameters (?a - agent ?c - cell ?p - pot ?k - num ?k2 - num)
    :precondition (and (at ?a ?c) (next-to ?c ?p) (holding ?a onion)
                       (pot-onions ?p ?k) (succ ?k ?k2))
    :effect (and (not (holding ?a onion)) (hand-empty ?a)
                 (not (pot-onions ?p ?k)) (pot-onions ?p ?k2)
                 (forall (?n - num) (not (delivered ?n)))))

  ; interact with empty hands on a filled pot: the soup is cooked at once
  (:action start-cooking
    :parameters (?a - agent ?c - cell ?p - pot ?k - num)
    :precondition (and (at ?a ?c) (next-to ?c ?p) (hand-empty ?a) (pot-onions ?p ?k))
    :effect (and (not (pot-onions ?p ?k)) (pot-ready ?p ?k)
                 (forall (?n - num) (not (delivered ?n)))))

  ; interact with a dish on a ready pot: the dish becomes a soup of k onions
  (:action plate-soup
    :parameters (?a - agent ?c - cell ?p - pot ?k - num ?s - soup)
    :precondition (and (at ?a ?c) (next-to ?c ?p) (holding ?a dish)
                       (pot-ready ?p ?k) (soup-size ?s ?k))
    :effect (and (not (holding ?a dish)) (holding ?a ?s)
                 (not (pot-ready ?p ?k)) (pot-empty ?p)
                 (forall (?n - num) (not (delivered ?n)))))

  (:action put-down
    :parameters (?a - agent ?c - cell ?t - counter ?i - item)
    :precondition (and (at ?a ?c) (next-to ?c ?t) (holding ?a ?i) (counter-empty ?t))
    :effect (and (not (holding ?a ?i)) (hand-empty ?a)
                 (not (counter-empty ?t)) (counter-holds ?t ?i)
                 (forall (?n - num) (not (delivered ?n)))))

  (:action pick-up
    :parameters (?a - agent ?c - cell ?t - counter ?i - item)
    :precondition (and (at ?a ?c) (next-to ?c ?t) (hand-empty ?a) (counter-holds ?t ?i))
    :effect (and (not (hand-empty ?a)) (holding ?a ?i)
                 (not (counter-holds ?t ?i)) (counter-empty ?t)
                 (forall (?n - num) (not (delivered ?n)))))

  (:action deliver
    :parameters (?a - agent ?c - cell ?v - serving ?s - soup ?k - num)
    :precondition (and (at ?a ?c) (next-to ?c ?v) (holding ?a ?s) (soup-size ?s ?k))
    :effect (and (not (holding ?a ?s)) (hand-empty ?a)
                 (forall (?n - num) (not (delivered ?n)))
                 (delivered ?k))))
