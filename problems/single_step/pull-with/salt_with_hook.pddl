;; Single-step evaluation task for pull-with: pull the salt into the workspace with the hook
;; Expected plan: pull-with(salt, hook)
(define (problem pull-with-salt-with-hook)
  (:domain tabletop)
  (:objects
    table - table
    hook - hook
    salt - can)
  (:init
    (on hook table)
    (on salt table)
    (inworkspace hook)
    (beyondworkspace salt))
  (:goal (inworkspace salt)))
