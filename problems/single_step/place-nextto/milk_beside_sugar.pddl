;; Single-step evaluation task for place-nextto: stand the milk beside the sugar
;; Expected plan: place-nextto(milk, sugar)
(define (problem place-nextto-milk-beside-sugar)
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
