;; The goal of milk_apart.pddl written with a quantifier, a disjunction and an
;; implication: no box stands next to the sugar, one box is on the other, and the milk
;; carries the sugar only where the milk is within reach. The closed loop grounds the
;; formula over the perceived objects at every test.
;; Optimal plan (1 skill): place-onto(sugar, milk).
(define (problem milk-apart-formula)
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
    (forall (?b - box) (not (nextto ?b sugar)))
    (or (on sugar milk) (on milk sugar))
    (imply (on sugar milk) (inworkspace milk)))))
