# The recipe of the shipped place-onto checkpoint (skills/place_onto.pt), in the paper's
# regime: every task drawn from the prior p(w), only the policy acts, no aids (`aids: []`
# in the checkpoint). Every field is a TrainConfig field. Reproduce it with
#   atr-train --skill place-onto --seed 0 --config skills/training_place_onto.yaml \
#             --out runs/shipped/place-onto
# (about 22 minutes on one core) and copy runs/shipped/place-onto/policy.pt to
# skills/place_onto.pt. Where it departs from the paper's hyperparameters (none of these
# reads the simulator; docs/benchmarks.md measures them):
# - applicable_targets: the prior draws (i, j) among the pairs the PDDL action applies to
#   (the domain's own information);
# - ATR's softmax at temperature 0.05 over 32 candidates (at 1.0 it barely prefers any);
# - updates_per_success 0.25: at most one gradient step per four stored successes; with
#   one step every iteration the mean fits the exploration noise of the few successes
#   (0.70 on the default suite after 2000 iterations, against 0.96 after 1000 here);
# - heights "support" (p_i from the top of i's cloud, p_j as the drop of i's bottom above
#   j's support) and an initial mean a designer would guess: grasp 2 cm below i's top,
#   let go 2 cm above j's support, centred on both;
# - 4000 iterations instead of 10,000.
sampler: atr
iterations: 4000
eval_every: 500
eval_episodes: 20
eval_sampled_episodes: 20
applicable_targets: true
sampler_batch: 32
updates_per_success: 0.25
sampler_options:
  temperature: 0.05
policy:
  action_frame: objects
  heights: support
  initial_action: [0.0, 0.0, -0.02, 0.0, 0.0, 0.02]
  initial_std: 0.01
