;; A fixed object's workspace fact: the init states (inworkspace rack), as a user
;; writes naturally, and so does the goal. The generator stands the rack in the
;; workspace, the closed loop perceives the fact back, and the goal holds once the
;; sugar is on the rack.
;; Optimal plan (1 skill): place-onto(sugar, rack).
(define (problem sugar-on-rack)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    sugar - box)
  (:init
    (on rack table)
    (on sugar table)
    (inworkspace rack)
    (inworkspace sugar))
  (:goal (and
    (on sugar rack)
    (inworkspace rack))))
