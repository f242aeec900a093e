;; Single-step evaluation task for place-nextto: stand the yogurt beside the rack
;; Expected plan: place-nextto(yogurt, rack)
(define (problem place-nextto-yogurt-beside-rack)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    hook - hook
    yogurt - box)
  (:init
    (on rack table)
    (on yogurt table)
    (on hook table)
    (inworkspace yogurt)
    (inworkspace hook))
  (:goal (nextto yogurt rack)))
