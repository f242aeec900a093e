;; Single-step evaluation task for push-under: push the salt can under the rack
;; Expected plan: push-under(salt, rack)
(define (problem push-under-salt-under-rack)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    pasta - box
    salt - can)
  (:init
    (on rack table)
    (on salt table)
    (on pasta table)
    (inworkspace salt)
    (inworkspace pasta))
  (:goal (under salt rack)))
