;; Stand the container, with the salt in it, beside the rack. place-nextto would have to
;; take the salt out first; push-nextto slides the container with its contents.
;; Optimal plan with the plugin: push-nextto(container, rack).
(define (problem container-beside-rack)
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
  (:goal (and
    (nextto container rack)
    (on salt container))))
