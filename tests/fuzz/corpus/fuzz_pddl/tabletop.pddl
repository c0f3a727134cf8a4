; The tabletop domain of paper 000 for planner.symbolic: one robot arm moves objects with
; pick_and_place (split here by where the object comes from and where it goes, because STRIPS has no
; conditional effects) and opens and closes doors. The table is the constant `table`.
;
; Static facts come from the object catalog: movable, support (a flat top: blocks, cylinders, the
; microwave), container (bowl, box, microwave), has-door (microwave). Fluents: on, in, opened,
; occupied (something is on it), filled (something is in it; kept once set within one plan).
; `under` is derived by the planner from chains of `on`; `next_to` is observed, never planned for.
(define (domain tabletop)
  (:requirements :typing :negative-preconditions)
  (:types thing)
  (:constants table - thing)
  (:predicates
    (on ?a - thing ?b - thing)
    (in ?a - thing ?b - thing)
    (next_to ?a - thing ?b - thing)
    (movable ?a - thing)
    (support ?b - thing)
    (container ?b - thing)
    (has-door ?b - thing)
    (opened ?b - thing)
    (occupied ?b - thing)
    (filled ?b - thing))

  ; From on top of something (the table included) onto another object's flat top.
  (:action pick_and_place_on_from_on
    :parameters (?a - thing ?from - thing ?b - thing)
    :precondition (and (movable ?a) (on ?a ?from) (support ?b) (not (occupied ?b)) (not (occupied ?a)) (not (filled ?a)) (not (= ?a ?b)))
    :effect (and (not (on ?a ?from)) (not (occupied ?from)) (on ?a ?b) (occupied ?b)))

  (:action pick_and_place_on_from_in
    :parameters (?a - thing ?from - thing ?b - thing)
    :precondition (and (movable ?a) (in ?a ?from) (support ?b) (not (occupied ?b)) (not (occupied ?a)) (not (filled ?a)) (not (= ?a ?b))
                       (not (has-door ?from)))
    :effect (and (not (in ?a ?from)) (on ?a ?b) (occupied ?b)))

  (:action pick_and_place_on_from_in_door
    :parameters (?a - thing ?from - thing ?b - thing)
    :precondition (and (movable ?a) (in ?a ?from) (has-door ?from) (opened ?from) (support ?b) (not (occupied ?b)) (not (occupied ?a))
                       (not (filled ?a)) (not (= ?a ?b)))
    :effect (and (not (in ?a ?from)) (on ?a ?b) (occupied ?b)))

  ; Onto the table (always room there).
  (:action pick_and_place_table_from_on
    :parameters (?a - thing ?from - thing)
    :precondition (and (movable ?a) (on ?a ?from) (not (= ?from table)) (not (occupied ?a)) (not (filled ?a)))
    :effect (and (not (on ?a ?from)) (not (occupied ?from)) (on ?a table)))

  (:action pick_and_place_table_from_in
    :parameters (?a - thing ?from - thing)
    :precondition (and (movable ?a) (in ?a ?from) (not (has-door ?from)) (not (occupied ?a)) (not (filled ?a)))
    :effect (and (not (in ?a ?from)) (on ?a table)))

  (:action pick_and_place_table_from_in_door
    :parameters (?a - thing ?from - thing)
    :precondition (and (movable ?a) (in ?a ?from) (has-door ?from) (opened ?from) (not (occupied ?a)) (not (filled ?a)))
    :effect (and (not (in ?a ?from)) (on ?a table)))

  ; Into a container without a door, or with its door open.
  (:action pick_and_place_in_from_on
    :parameters (?a - thing ?from - thing ?b - thing)
    :precondition (and (movable ?a) (on ?a ?from) (container ?b) (not (has-door ?b)) (not (occupied ?a)) (not (filled ?a)) (not (= ?a ?b)))
    :effect (and (not (on ?a ?from)) (not (occupied ?from)) (in ?a ?b) (filled ?b)))

  (:action pick_and_place_in_door_from_on
    :parameters (?a - thing ?from - thing ?b - thing)
    :precondition (and (movable ?a) (on ?a ?from) (container ?b) (has-door ?b) (opened ?b) (not (occupied ?a)) (not (filled ?a)))
    :effect (and (not (on ?a ?from)) (not (occupied ?from)) (in ?a ?b) (filled ?b)))

  (:action pick_and_place_in_from_in
    :parameters (?a - thing ?from - thing ?b - thing)
    :precondition (and (movable ?a) (in ?a ?from) (not (has-door ?from)) (container ?b) (not (has-door ?b)) (not (occupied ?a)) (not (filled ?a))
                       (not (= ?a ?b)) (not (= ?from ?b)))
    :effect (and (not (in ?a ?from)) (in ?a ?b) (filled ?b)))

  (:action open
    :parameters (?b - thing)
    :precondition (and (has-door ?b) (not (opened ?b)))
    :effect (opened ?b))

  (:action close
    :parameters (?b - thing)
    :precondition (and (has-door ?b) (opened ?b))
    :effect (not (opened ?b)))
)
