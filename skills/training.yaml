# The recipe of the shipped pull-with checkpoint (skills/pull_with.pt), with aids (the
# feasible-task generator and the scripted warm-up); place-onto's and place-nextto's
# recipes (skills/training_place_*.yaml) use none. Every field is a TrainConfig field.
# Reproduce it with
#   atr-train --skill pull-with --sampler atr --seed 0 --config skills/training.yaml \
#             --iterations 2500 --out runs/shipped/pull-with
# and copy runs/shipped/pull-with/policy.pt to skills/pull_with.pt. docs/training.md gives
# each shipped checkpoint's exact command.
# It is the small-budget recipe of benchmarks/skill_learning_bootstrap.yaml (each
# deviation from the paper is explained there and in docs/benchmarks.md) at 1500
# iterations instead of the paper's 10,000, which do not fit the 2-core budget.
sampler: atr
iterations: 1500
eval_every: 500
eval_episodes: 20
eval_sampled_episodes: 20
typed_targets: true
p_generator: 0.5
updates_per_success: 2
scripted_warmup_iterations: 300
scripted_fraction: 0.5
policy:
  action_frame: objects
