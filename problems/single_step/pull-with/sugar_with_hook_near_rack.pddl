;; Single-step evaluation task for pull-with: pull the sugar into the workspace with the hook; the rack stands nearby
;; Expected plan: pull-with(sugar, hook)
(define (problem pull-with-sugar-with-hook-near-rack)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    hook - hook
    sugar yogurt - box)
  (:init
    (on rack table)
    (on hook table)
    (on sugar table)
    (on yogurt rack)
    (inworkspace hook)
    (beyondworkspace sugar)
    (inworkspace yogurt))
  (:goal (inworkspace sugar)))
