;; Single-step evaluation task for pull-with: pull the container into the workspace with the hook
;; Expected plan: pull-with(container, hook)
(define (problem pull-with-container-with-hook)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    container - container
    hook - hook)
  (:init
    (on rack table)
    (on hook table)
    (on container table)
    (inworkspace hook)
    (beyondworkspace container))
  (:goal (inworkspace container)))
