;; The push-nextto action, added to the tabletop domain by the atr-push-nextto plugin.
;; Push i along the table until it stands beside j. Unlike place-nextto nothing is
;; lifted, so a container slides with its contents in it.
(:action push-nextto
  :parameters (?i - movable ?j - object)
  :precondition (and
    (not (= ?i ?j))
    (inworkspace ?i)
    (exists (?t - table) (on ?i ?t))
    (not (exists (?r - rack) (under ?i ?r)))
    (or (exists (?c - container) (= ?i ?c))
        (not (exists (?x - movable) (on ?x ?i))))
    (not (nextto ?i ?j))
    (not (beyondworkspace ?j))
    (exists (?t - table) (on ?j ?t)))
  :effect (and
    (forall (?x - object) (and (not (nextto ?i ?x)) (not (nextto ?x ?i))))
    (nextto ?i ?j)))
