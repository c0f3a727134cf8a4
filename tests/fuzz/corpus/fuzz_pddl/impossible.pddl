; The microwave is not movable: it can never be put in the bowl.
(define (problem impossible) (:domain tabletop)
  (:objects microwave_1 bowl_1 - thing)
  (:init (support microwave_1) (container microwave_1) (has-door microwave_1) (movable bowl_1) (container bowl_1) (on bowl_1 table))
  (:goal (in microwave_1 bowl_1)))
