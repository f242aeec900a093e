;; Single-step evaluation task for pull-with: pull the milk into the workspace with the hook
;; Expected plan: pull-with(milk, hook)
(define (problem pull-with-milk-with-hook)
  (:domain tabletop)
  (:objects
    table - table
    hook - hook
    milk sugar - box)
  (:init
    (on hook table)
    (on milk table)
    (on sugar table)
    (inworkspace hook)
    (beyondworkspace milk)
    (inworkspace sugar))
  (:goal (inworkspace milk)))
