;; Single-step evaluation task for push-nextto: push the milk until it stands beside the sugar.
;; Expected plan: push-nextto(milk, sugar)
(define (problem push-nextto-milk-beside-sugar)
  (:domain tabletop)
  (:objects
    table - table
    milk sugar - box)
  (:init
    (on milk table)
    (on sugar table)
    (inworkspace milk)
    (inworkspace sugar))
  (:goal (nextto milk sugar)))
