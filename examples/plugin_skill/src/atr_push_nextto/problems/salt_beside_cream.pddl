;; Single-step evaluation task for push-nextto: push the salt can until it stands beside the
;; cream. Expected plan: push-nextto(salt, cream)
(define (problem push-nextto-salt-beside-cream)
  (:domain tabletop)
  (:objects
    table - table
    salt - can
    cream - box)
  (:init
    (on salt table)
    (on cream table)
    (inworkspace salt)
    (inworkspace cream))
  (:goal (nextto salt cream)))
