# The recipe of the shipped place-nextto checkpoint (skills/place_nextto.pt); every field
# is a TrainConfig field. Reproduce it with
#   atr-train --skill place-nextto --sampler atr --seed 0 \
#             --config skills/training_place_nextto.yaml --out runs/shipped/place-nextto
# and copy runs/shipped/place-nextto/policy.pt to skills/place_nextto.pt.
# skills/training.yaml's recipe with three changes (docs/benchmarks.md measures each):
# - action_frame "corner": p_j on the side of j that faces i, its origin where i's
#   footprint touches j's at the end of that side nearer i, so that releasing i beside j
#   is one constant (a gap of about 1.5 cm) whatever the objects' sizes and poses, and
#   beside a rack i stands by a leg, clear of the opening a later push goes through (the
#   "beside" frame, without the move along the side, put the cream of unstack_and_store
#   in the sugar's way); in the "objects" frame the successes lie in four clusters whose
#   offsets grow with the sizes, and no head fitted them;
# - a mixture of four Gaussians: the scripted warm-up's successes on other sides (0.29 of
#   them on 100 generated tasks, mostly where the side facing i leaves the hand no room)
#   take their own components instead of pulling one Gaussian's mean off that side (the
#   same run with one Gaussian: 0.06 / 0.42 on 50 + 50 episodes, against 0.92 / 0.74);
# - 2500 iterations, 1000 of them with the scripted warm-up (as for place-onto).
sampler: atr
iterations: 2500
eval_every: 500
eval_episodes: 20
eval_sampled_episodes: 20
typed_targets: true
p_generator: 0.5
updates_per_success: 2
scripted_warmup_iterations: 1000
scripted_fraction: 0.5
policy:
  action_frame: corner
  components: 4
