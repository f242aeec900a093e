;; move-apart: move i away from j, which it stands next to. Its effect only deletes atoms:
;; the goal of a skill may be a deletion.
(:action move-apart
  :parameters (?i - movable ?j - object)
  :precondition (and
    (not (= ?i ?j))
    (nextto ?i ?j)
    (inworkspace ?i)
    (exists (?t - table) (on ?i ?t))
    (not (exists (?x - movable) (on ?x ?i))))
  :effect (and
    (not (nextto ?i ?j))
    (not (nextto ?j ?i))))
