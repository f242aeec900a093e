# A pull-with recipe with aids (the feasible-task generator for half the tasks and the
# scripted warm-up), the recipe of the pull-with checkpoint shipped before the aid-free
# one (skills/training_pull_with.yaml); docs/benchmarks.md measures the two. Every field
# is a TrainConfig field. Run it with
#   atr-train --skill pull-with --sampler atr --seed 0 --config benchmarks/aided_pull_with.yaml \
#             --iterations 2500 --out runs/aided/pull-with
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
