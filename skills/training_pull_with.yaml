# The recipe of the shipped pull-with checkpoint (skills/pull_with.pt), in the paper's
# regime: every task drawn from the prior p(w), only the policy acts, no aids (`aids: []`
# in the checkpoint). Every field is a TrainConfig field. Reproduce it with
#   atr-train --skill pull-with --seed 0 --config skills/training_pull_with.yaml \
#             --out runs/shipped/pull-with
# (about 30 minutes on two busy cores) and copy runs/shipped/pull-with/policy.pt to
# skills/pull_with.pt. Where it departs from the paper's hyperparameters (none of these
# reads the simulator; docs/benchmarks.md measures them):
# - applicable_targets: the prior draws (i, j) among the pairs the PDDL action applies to
#   (the domain's own information);
# - ATR's softmax at temperature 0.05 over 32 candidates;
# - updates_per_success 1: at most one gradient step per stored success;
# - the "behind" action frame: p_i's x axis from the robot base toward i, its origin at
#   the far edge of i's cloud; p_j along the handle of the L fitted to j's cloud, moved
#   by i's depth away from the head (in the "handle" frame, with origins at the middles,
#   the same run reached 0.72 on the single-step problems against 0.88 here: the
#   container's head went down on the container);
# - exploration 3 cm wide horizontally and 1 cm (p_i) and 0.5 cm (p_j) in height: at 1 cm
#   everywhere the mean never moved from the bounds' middle (0.45 / 0.65 after 3000
#   iterations, 0.50 / 0.70 at the start);
# - 6000 iterations instead of 10,000.
sampler: atr
iterations: 6000
eval_every: 1000
eval_episodes: 20
eval_sampled_episodes: 20
applicable_targets: true
sampler_batch: 32
updates_per_success: 1
collect_workers: 0
sampler_options:
  temperature: 0.05
policy:
  action_frame: behind
  heights: reference
  initial_std: [0.03, 0.03, 0.01, 0.03, 0.03, 0.005]
