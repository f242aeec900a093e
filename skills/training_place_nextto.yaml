# The recipe of the shipped place-nextto checkpoint (skills/place_nextto.pt), in the
# paper's regime: every task drawn from the prior p(w), only the policy acts, no aids
# (`aids: []` in the checkpoint). Every field is a TrainConfig field. Reproduce it with
#   atr-train --skill place-nextto --seed 0 --config skills/training_place_nextto.yaml \
#             --out runs/shipped/place-nextto
# (about 21 minutes on one core) and copy runs/shipped/place-nextto/policy.pt to
# skills/place_nextto.pt. Where it departs from the paper's hyperparameters (none of
# these reads the simulator; docs/benchmarks.md measures them):
# - applicable_targets: the prior draws (i, j) among the pairs the PDDL action applies to
#   (the domain's own information);
# - ATR's softmax at temperature 0.05 over 32 candidates (at 1.0 it barely prefers any);
# - updates_per_success 0.25: at most one gradient step per four stored successes (the
#   same run with 2 steps per success reached 0.70 / 0.64 after 10,000 iterations);
# - action_frame "corner": p_j on the side of j that faces i, its origin where i's
#   footprint touches j's at the end of that side nearer i, so that releasing i beside j
#   is about one offset whatever the sizes and poses, read from the point clouds;
# - 6000 iterations instead of 10,000.
sampler: atr
iterations: 6000
eval_every: 2000
eval_episodes: 20
eval_sampled_episodes: 20
applicable_targets: true
sampler_batch: 32
updates_per_success: 0.25
sampler_options:
  temperature: 0.05
policy:
  action_frame: corner
  heights: reference
  initial_std: 0.01
