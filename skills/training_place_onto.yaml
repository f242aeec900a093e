# The recipe of the shipped place-onto checkpoint (skills/place_onto.pt); every field is
# a TrainConfig field. Reproduce it with
#   atr-train --skill place-onto --sampler atr --seed 0 \
#             --config skills/training_place_onto.yaml --out runs/shipped/place-onto
# and copy runs/shipped/place-onto/policy.pt to skills/place_onto.pt.
# skills/training.yaml's recipe with two changes (docs/benchmarks.md measures each):
# - heights "support": p_i's height from the top of i's cloud, p_j's as the drop of i's
#   bottom above j's support (a box's or rack's top, a container's floor), so that letting
#   go just above any support is one constant; measured from the reference points the
#   learned release height was one for all, and over a container it let go at the rim
#   (the salt of salt_in_container dropped 9 cm and tipped);
# - 1000 of the 1500 iterations with the scripted warm-up (300 in skills/training.yaml).
sampler: atr
iterations: 1500
eval_every: 500
eval_episodes: 20
eval_sampled_episodes: 20
typed_targets: true
p_generator: 0.5
updates_per_success: 2
scripted_warmup_iterations: 1000
scripted_fraction: 0.5
policy:
  action_frame: objects
  heights: support
