;; Single-step evaluation task for push-under: push the container holding the salt under the rack
;; Expected plan: push-under(container, rack)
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
