; tidykb tidy-up domain (PDDL 2.1 subset that Fast Downward and ENHSP both accept).
;
; Why this shape:
; - The only numeric functions are static costs (place-cost, move-cost) used in
;   (increase (total-cost) ...). Fast Downward supports action costs but not general
;   numeric fluents, so nothing else is numeric.
; - The goal "item ?o is on any of its candidate spots" is encoded as (tidied ?o), which
;   only `place` on a (candidate ?o ?s) spot achieves. A literal disjunctive goal makes the
;   FD translator introduce axioms, which A* with LM-cut (the optimal configuration) rejects.
; - No conditional effects: LM-cut does not support them. So `open` only flips the door, and
;   a spot behind a door is reachable through an existential precondition over its door
;   (the FD translator turns it into an extra action parameter).
; - (accessible ?s) is static here: reachable without opening anything. A spot behind a
;   door is (operable ?s) and is reachable exactly while its door is open.
; - A spot is a region that holds many things. Room is not counted here: the KB reserves a
;   goal pose for each (item, candidate spot) pair (reasoner.semantic.goal_poses), clear of
;   everything the patrol saw and of every other reserved pose, and lists as candidates only
;   the spots where it found one. So any set of placements the plan picks fits together, and
;   picking an item frees its own footprint only (a plan never needs to count on it).
;   (occupied ?s) means the spot has no room at all: the robot found it full on arrival and
;   replanned. Discrete reserved poses instead of a numeric capacity fluent keep the domain
;   in the STRIPS + action-costs fragment that A* with LM-cut (the optimal search) accepts.
(define (domain tidy)
  (:requirements :strips :typing :negative-preconditions :disjunctive-preconditions
                 :existential-preconditions :action-costs)

  (:types robot item spot location door)

  (:predicates
    (on ?o - item ?s - spot)
    (at ?r - robot ?l - location)
    (onhand ?r - robot ?o - item)
    (handempty ?r - robot)
    (accessible ?s - spot)
    (occupied ?s - spot)
    (operable ?s - spot)
    (spot-at ?s - spot ?l - location)
    (door-at ?d - door ?l - location)
    (door-of ?d - door ?s - spot)
    (door-open ?d - door)
    (candidate ?o - item ?s - spot)
    (tidied ?o - item))

  (:functions
    (total-cost) - number
    (place-cost ?o - item ?s - spot) - number
    (move-cost ?from - location ?to - location) - number)

  (:action move-to
    :parameters (?r - robot ?from - location ?to - location)
    :precondition (and (at ?r ?from) (not (at ?r ?to)))
    :effect (and (not (at ?r ?from)) (at ?r ?to)
                 (increase (total-cost) (move-cost ?from ?to))))

  (:action pick
    :parameters (?r - robot ?o - item ?s - spot ?l - location)
    :precondition (and (at ?r ?l) (spot-at ?s ?l) (on ?o ?s) (handempty ?r)
                       (or (accessible ?s)
                           (exists (?d - door) (and (operable ?s) (door-of ?d ?s) (door-open ?d)))))
    :effect (and (onhand ?r ?o) (not (handempty ?r))
                 (not (on ?o ?s)) (not (tidied ?o))
                 (increase (total-cost) 1)))

  (:action place
    :parameters (?r - robot ?o - item ?s - spot ?l - location)
    :precondition (and (at ?r ?l) (spot-at ?s ?l) (onhand ?r ?o) (candidate ?o ?s)
                       (not (occupied ?s))
                       (or (accessible ?s)
                           (exists (?d - door) (and (operable ?s) (door-of ?d ?s) (door-open ?d)))))
    :effect (and (on ?o ?s) (tidied ?o) (handempty ?r)
                 (not (onhand ?r ?o))
                 (increase (total-cost) (place-cost ?o ?s))))

  ; Opening and closing do not need an empty hand: the robot opens the fridge while holding
  ; the bottle (move, pick, move, open, place, close).
  (:action open
    :parameters (?r - robot ?d - door ?l - location)
    :precondition (and (at ?r ?l) (door-at ?d ?l) (not (door-open ?d)))
    :effect (and (door-open ?d) (increase (total-cost) 1)))

  (:action close
    :parameters (?r - robot ?d - door ?l - location)
    :precondition (and (at ?r ?l) (door-at ?d ?l) (door-open ?d))
    :effect (and (not (door-open ?d)) (increase (total-cost) 1)))
)
