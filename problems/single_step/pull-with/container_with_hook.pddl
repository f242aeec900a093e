;; Single-step evaluation task for pull-with: pull the container into the workspace with the hook
;; Expected plan: pull-with(container, hook)
;; The hook's head is longer than the container is wide, so that its handle passes beside
;; the container when the head goes down behind it (with the default 0.15 m head and
;; 0.20 x 0.25 m container the handle lands on the container: the scripted policy solved
;; none of 10 seeds). The container is the one of salt_in_container.
;; size hook 0.30 0.24 0.02
;; size container 0.16 0.16 0.11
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
