;; Single-step evaluation task for push-under: push the milk under the rack with other boxes around
;; Expected plan: push-under(milk, rack)
(define (problem push-under-milk-under-rack-among-boxes)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    milk yogurt cream - box)
  (:init
    (on rack table)
    (on milk table)
    (on yogurt table)
    (on cream rack)
    (inworkspace milk)
    (inworkspace yogurt)
    (inworkspace cream))
  (:goal (under milk rack)))
