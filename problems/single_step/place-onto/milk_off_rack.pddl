;; Single-step evaluation task for place-onto: take the milk off the rack and put it on the table
;; Expected plan: place-onto(milk, table)
(define (problem place-onto-milk-off-rack)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    milk yogurt - box)
  (:init
    (on rack table)
    (on milk rack)
    (on yogurt table)
    (inworkspace milk)
    (inworkspace yogurt))
  (:goal (on milk table)))
