;; Single-step evaluation task for push-nextto: push the icecream until it stands beside the
;; rack, with two other boxes on the table. Expected plan: push-nextto(icecream, rack)
(define (problem push-nextto-icecream-beside-rack-among-boxes)
  (:domain tabletop)
  (:objects
    table - table
    rack - rack
    icecream pasta sugar - box)
  (:init
    (on rack table)
    (on icecream table)
    (on pasta table)
    (on sugar table)
    (inworkspace icecream)
    (inworkspace pasta)
    (inworkspace sugar))
  (:goal (nextto icecream rack)))
