;; Single-step evaluation task for place-onto: put the salt can into the container
;; Expected plan: place-onto(salt, container)
(define (problem place-onto-salt-into-container)
  (:domain tabletop)
  (:objects
    table - table
    container - container
    sugar - box
    salt - can)
  (:init
    (on container table)
    (on salt table)
    (on sugar table)
    (inworkspace container)
    (inworkspace salt)
    (inworkspace sugar))
  (:goal (on salt container)))
