# The best aid-free push-under run so far (docs/benchmarks.md, "Skill learning in the
# paper's regime"): no aids, every task from the prior, only the policy acts. Not shipped:
# in the closed loop it shoves another object under the rack with the one it pushes.
# Run it with
#   atr-train --skill push-under --seed 0 --config benchmarks/aid_free_push_under.yaml \
#             --out runs/aid-free/push-under
# Departures from the paper's hyperparameters, as in skills/training_pull_with.yaml:
# targets among the pairs the action applies to, ATR at temperature 0.05 over 32
# candidates, one gradient step per success, exploration 3 cm wide horizontally and 1 cm
# in height, and the "edge" frame with "level" heights from a designer's initial mean:
# lower the hand 3 cm behind i's back face at i's middle and push to 10 cm past the
# rack's edge that faces i, where the hand meets the plate (it reads nothing of any task).
sampler: atr
iterations: 8000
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
  action_frame: edge
  heights: level
  initial_std: [0.03, 0.03, 0.01, 0.03, 0.03, 0.01]
  initial_action: [-0.03, 0.0, 0.0, -0.10, 0.0, 0.0]
