;; Single-step evaluation task for place-nextto: stand the salt beside the container
;; Expected plan: place-nextto(salt, container)
(define (problem place-nextto-salt-beside-container)
  (:domain tabletop)
  (:objects
    table - table
    container - container
    yogurt - box
    salt - can)
  (:init
    (on container table)
    (on salt table)
    (on yogurt table)
    (inworkspace container)
    (inworkspace salt)
    (inworkspace yogurt))
  (:goal (nextto salt container)))
