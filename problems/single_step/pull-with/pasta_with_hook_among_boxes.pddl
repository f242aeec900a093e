;; Single-step evaluation task for pull-with: pull the pasta into the workspace with the hook among other boxes
;; Expected plan: pull-with(pasta, hook)
(define (problem pull-with-pasta-with-hook-among-boxes)
  (:domain tabletop)
  (:objects
    table - table
    hook - hook
    pasta cream icecream - box)
  (:init
    (on hook table)
    (on pasta table)
    (on cream table)
    (on icecream table)
    (inworkspace hook)
    (beyondworkspace pasta)
    (inworkspace cream)
    (beyondworkspace icecream))
  (:goal (inworkspace pasta)))
