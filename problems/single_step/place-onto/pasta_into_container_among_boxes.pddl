;; Single-step evaluation task for place-onto: put the pasta into the container among other boxes
;; Expected plan: place-onto(pasta, container)
(define (problem place-onto-pasta-into-container-among-boxes)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    container - container
    pasta icecream cream - box)
  (:init
    (on rack table)
    (on container table)
    (on pasta table)
    (on icecream table)
    (on cream rack)
    (inworkspace container)
    (inworkspace pasta)
    (inworkspace icecream)
    (inworkspace cream))
  (:goal (on pasta container)))
