; Task 3 of paper 000 as planner.symbolic poses it: the kiwi into the closed microwave.
(define (problem task3_microwave) (:domain tabletop)
  (:objects microwave_1 kiwi_1 lemon_1 red_block_1 - thing)
  (:init
    (support microwave_1) (container microwave_1) (has-door microwave_1)
    (movable kiwi_1) (on kiwi_1 table)
    (movable lemon_1) (on lemon_1 table)
    (movable red_block_1) (support red_block_1) (on red_block_1 table))
  (:goal (and (in kiwi_1 microwave_1))))
