;; Single-step evaluation task for push-under: push the container holding the salt under the rack
;; Expected plan: push-under(container, rack)
;; Size: the rack is taller than the default (0.13 m, underside 0.11 m): the salt standing
;; in the container reaches 0.112 m, and no push could take it under the default plate.
;; size rack 0.22 0.40 0.18
(define (problem push-under-filled-container-under-rack)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    container - container
    salt - can)
  (:init
    (on rack table)
    (on container table)
    (on salt container)
    (inworkspace container)
    (inworkspace salt))
  (:goal (under container rack)))
