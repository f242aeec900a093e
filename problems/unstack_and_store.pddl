;; The cream box sits on the sugar box. Store the sugar under the rack, the cream
;; beside the rack and the pasta in the container. The sugar must be cleared before
;; it can be pushed.
;; Optimal plan (3 skills): place-nextto(cream, rack) before push-under(sugar, rack),
;;                          and place-onto(pasta, container).
(define (problem unstack-and-store)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    container - container
    sugar cream pasta - box)
  (:init
    (on rack table)
    (on container table)
    (on sugar table)
    (on cream sugar)
    (on pasta table)
    (inworkspace container)
    (inworkspace sugar)
    (inworkspace cream)
    (inworkspace pasta))
  (:goal (and
    (under sugar rack)
    (nextto cream rack)
    (on pasta container))))
