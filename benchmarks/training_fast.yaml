# The fast training settings of the throughput benchmark (issue 5, point 8):
# benchmarks/aided_pull_with.yaml (an aided pull-with recipe) with 32 candidates
# per ATR proposal instead of 64 and a collector process:
#   python benchmarks/training.py --samplers atr --workers 1 --config benchmarks/training_fast.yaml
# What a skill trained this way reaches: docs/benchmarks.md, "A policy trained with the
# fast settings"; the shipped checkpoints were trained with 64 candidates.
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
physics_hz: 120
sampler_batch: 32
collect_workers: 1
