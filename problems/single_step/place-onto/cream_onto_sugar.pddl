;; Single-step evaluation task for place-onto: stack the cream box on the sugar box
;; Expected plan: place-onto(cream, sugar)
(define (problem place-onto-cream-onto-sugar)
  (:domain tabletop)
  (:objects
    table - table
    sugar cream milk - box)
  (:init
    (on sugar table)
    (on cream table)
    (on milk table)
    (inworkspace sugar)
    (inworkspace cream)
    (inworkspace milk))
  (:goal (on cream sugar)))
