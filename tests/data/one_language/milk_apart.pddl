;; A negative goal: the milk and the sugar stand side by side; afterwards the milk is
;; still on the table but no longer next to the sugar. atr-plan --symbolic plans it,
;; and atr-plan runs it in simulation.
;; Optimal plan (1 skill): place-onto(sugar, milk).
(define (problem milk-apart)
  (:domain tabletop)
  (:objects
    table - table
    milk sugar - box)
  (:init
    (on milk table)
    (on sugar table)
    (nextto milk sugar)
    (inworkspace milk)
    (inworkspace sugar))
  (:goal (and
    (on milk table)
    (not (nextto milk sugar)))))
