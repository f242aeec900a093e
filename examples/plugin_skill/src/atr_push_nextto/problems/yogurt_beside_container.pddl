;; Single-step evaluation task for push-nextto: push the yogurt until it stands beside the
;; container. Expected plan: push-nextto(yogurt, container)
(define (problem push-nextto-yogurt-beside-container)
  (:domain tabletop)
  (:objects
    table - table
    container - container
    yogurt - box)
  (:init
    (on container table)
    (on yogurt table)
    (inworkspace container)
    (inworkspace yogurt))
  (:goal (nextto yogurt container)))
