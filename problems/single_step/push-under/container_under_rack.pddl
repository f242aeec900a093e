;; Single-step evaluation task for push-under: push the empty container under the rack
;; Expected plan: push-under(container, rack)
(define (problem push-under-container-under-rack)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    container - container
    hook - hook)
  (:init
    (on rack table)
    (on container table)
    (on hook table)
    (inworkspace container)
    (inworkspace hook))
  (:goal (under container rack)))
