;; Single-step evaluation task for place-onto: put the yogurt on the rack
;; Expected plan: place-onto(yogurt, rack)
(define (problem place-onto-yogurt-onto-rack)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    yogurt - box)
  (:init
    (on rack table)
    (on yogurt table)
    (inworkspace yogurt))
  (:goal (on yogurt rack)))
