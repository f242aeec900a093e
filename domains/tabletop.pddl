;; The tabletop domain of atr-tamp: four manipulation skills over a scene graph.
;;
;; A problem is complete when it lists its objects with types, its on/under/nextto
;; relations and, for every movable object, either (inworkspace ?o) or
;; (beyondworkspace ?o). Everything else (what is clear, what is a surface) is
;; derived here from types and relations.
;;
;; Relations:  (on a b)      a rests on, or inside, b
;;             (under a b)   a stands below the top plate of rack b
;;             (nextto a b)  a stands on the table beside b
(define (domain tabletop)
  (:requirements :strips :typing :negative-preconditions :equality
                 :existential-preconditions :disjunctive-preconditions
                 :conditional-effects)
  (:types
    table rack movable - object
    container hook box can - movable)
  (:predicates
    (on ?a - object ?b - object)
    (under ?a - object ?b - object)
    (nextto ?a - object ?b - object)
    (inworkspace ?a - object)
    (beyondworkspace ?a - object))

  ;; Pick i and put it on (or into) j. i must be reachable, have nothing on it and not
  ;; be trapped under a rack; j must be reachable, not a hook and not under a rack. A
  ;; box or can carries at most one object; the table, a rack or a container carry many.
  (:action place-onto
    :parameters (?i - movable ?j - object)
    :precondition (and
      (not (= ?i ?j))
      (inworkspace ?i)
      (not (on ?i ?j))
      (not (exists (?x - movable) (on ?x ?i)))
      (not (exists (?r - rack) (under ?i ?r)))
      (not (beyondworkspace ?j))
      (not (exists (?h - hook) (= ?j ?h)))
      (not (exists (?r - rack) (under ?j ?r)))
      (or (exists (?t - table) (= ?j ?t))
          (exists (?r - rack) (= ?j ?r))
          (exists (?c - container) (= ?j ?c))
          (not (exists (?x - movable) (on ?x ?j)))))
    :effect (and
      (forall (?x - object) (and (not (on ?i ?x)) (not (nextto ?i ?x)) (not (nextto ?x ?i))))
      (on ?i ?j)))

  ;; Pick i and put it on the table beside j. i as for place-onto; j must be reachable,
  ;; not the table itself and not under a rack.
  (:action place-nextto
    :parameters (?i - movable ?j - object)
    :precondition (and
      (not (= ?i ?j))
      (inworkspace ?i)
      (not (nextto ?i ?j))
      (not (exists (?x - movable) (on ?x ?i)))
      (not (exists (?r - rack) (under ?i ?r)))
      (not (beyondworkspace ?j))
      (not (exists (?t - table) (= ?j ?t)))
      (not (exists (?r - rack) (under ?j ?r))))
    :effect (and
      (forall (?x - object) (and (not (on ?i ?x)) (not (nextto ?i ?x)) (not (nextto ?x ?i))))
      (forall (?t - table) (on ?i ?t))
      (nextto ?i ?j)))

  ;; Push i, standing on the table, under rack j. Only a container may carry other
  ;; objects while it is pushed; a stack of boxes would not pass under the plate.
  (:action push-under
    :parameters (?i - movable ?j - rack)
    :precondition (and
      (inworkspace ?i)
      (not (under ?i ?j))
      (exists (?t - table) (on ?i ?t))
      (or (exists (?c - container) (= ?i ?c))
          (not (exists (?x - movable) (on ?x ?i)))))
    :effect (and
      (forall (?x - object) (and (not (nextto ?i ?x)) (not (nextto ?x ?i))))
      (under ?i ?j)))

  ;; Grasp hook j (reachable, with nothing on it) and pull i, standing on the table
  ;; beyond the workspace with nothing on it, into the workspace.
  (:action pull-with
    :parameters (?i - movable ?j - hook)
    :precondition (and
      (not (= ?i ?j))
      (beyondworkspace ?i)
      (inworkspace ?j)
      (exists (?t - table) (on ?i ?t))
      (not (exists (?x - movable) (on ?x ?i)))
      (not (exists (?x - movable) (on ?x ?j)))
      (not (exists (?r - rack) (under ?j ?r))))
    :effect (and
      (forall (?x - object) (and (not (nextto ?i ?x)) (not (nextto ?x ?i))))
      (not (beyondworkspace ?i))
      (inworkspace ?i))))
