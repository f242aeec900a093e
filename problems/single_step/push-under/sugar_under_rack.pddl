;; Single-step evaluation task for push-under: push the sugar under the rack
;; Expected plan: push-under(sugar, rack)
(define (problem push-under-sugar-under-rack)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    sugar - box)
  (:init
    (on rack table)
    (on sugar table)
    (inworkspace sugar))
  (:goal (under sugar rack)))
