(define (problem malformed) (:domain tabletop)
  (:objects kiwi_1 - thing)
  (:init (movable kiwi_1) (on kiwi_1 table)
  (:goal (in kiwi_1 kiwi_1)))
