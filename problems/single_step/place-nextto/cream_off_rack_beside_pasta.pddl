;; Single-step evaluation task for place-nextto: take the cream off the rack and stand it beside the pasta
;; Expected plan: place-nextto(cream, pasta)
(define (problem place-nextto-cream-off-rack-beside-pasta)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    cream pasta - box)
  (:init
    (on rack table)
    (on cream rack)
    (on pasta table)
    (inworkspace cream)
    (inworkspace pasta))
  (:goal (nextto cream pasta)))
