;; Single-step evaluation task for place-nextto: stand the ice cream beside the milk, out of the container
;; Expected plan: place-nextto(icecream, milk)
(define (problem place-nextto-icecream-beside-milk)
  (:domain tabletop)
  (:objects
    table - table
    container - container
    icecream milk sugar - box)
  (:init
    (on container table)
    (on icecream container)
    (on milk table)
    (on sugar table)
    (inworkspace container)
    (inworkspace icecream)
    (inworkspace milk)
    (inworkspace sugar))
  (:goal (nextto icecream milk)))
