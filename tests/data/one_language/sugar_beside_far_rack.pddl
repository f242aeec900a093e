;; The rack stands beyond the workspace, so the domain's place-nextto (j must not be
;; beyond the workspace) cannot stand the sugar beside it: atr-plan --symbolic finds no
;; plan, and neither does the closed loop, which perceives the rack beyond the
;; workspace as the init states.
(define (problem sugar-beside-far-rack)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    sugar - box)
  (:init
    (on rack table)
    (on sugar table)
    (beyondworkspace rack)
    (inworkspace sugar))
  (:goal (nextto sugar rack)))
