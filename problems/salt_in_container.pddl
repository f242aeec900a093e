;; The paper's introductory task: store the salt in the container under the rack.
;; The salt lies beyond the workspace; the hook is on the table; the container stands
;; on the table in front of the rack.
;; Optimal plan: pull-with(salt, hook), place-onto(salt, container),
;;               push-under(container, rack).
;; Sizes: the rack is taller than the default (0.13 m) so that the container with the
;; salt standing in it (0.112 m) passes under its plate, and the container is smaller
;; than the default (0.20 x 0.25 m) so that it passes between the rack's legs from any
;; side: the default one fits only through the long sides (which the generator turns
;; across the workspace, see atr_tamp/sim/generate.py).
;; size rack 0.22 0.40 0.18
;; size container 0.16 0.16 0.11
(define (problem salt-in-container)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    container - container
    hook - hook
    salt - can)
  (:init
    (on rack table)
    (on container table)
    (on hook table)
    (on salt table)
    (inworkspace container)
    (inworkspace hook)
    (beyondworkspace salt))
  (:goal (and
    (on salt container)
    (under container rack))))
