;; Fetch the milk from beyond the workspace, stand it beside the sugar, and put the
;; yogurt away on the rack.
;; Optimal plan (3 skills): pull-with(milk, hook), place-nextto(milk, sugar),
;;                          place-onto(yogurt, rack), in some order.
(define (problem milk-beside-sugar)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    hook - hook
    milk sugar yogurt - box)
  (:init
    (on rack table)
    (on hook table)
    (on milk table)
    (on sugar table)
    (on yogurt table)
    (inworkspace hook)
    (inworkspace sugar)
    (inworkspace yogurt)
    (beyondworkspace milk))
  (:goal (and
    (nextto milk sugar)
    (on yogurt rack))))
