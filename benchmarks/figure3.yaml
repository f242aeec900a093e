# The runs of the paper's Figure 3 (benchmarks/skill_learning.py --config benchmarks/figure3.yaml):
# the paper's regime (no aids: every task from the prior, only the policy acts) on each
# skill's shipped recipe, the same for every sampler. Top-level fields go to every run;
# `skills:` adds each skill's own: the fields of skills/training_<skill>.yaml (push-under:
# benchmarks/aid_free_push_under.yaml, its best aid-free recipe) but the sampler, the budget
# and the evaluations, which the grid sets; pull-with keeps the "handle" action frame its
# grid runs were started in (the shipped recipe's is now "behind"): every sampler of a
# skill must train in one frame. Evaluations every 1000 steps: the five
# single-step problems (50 episodes in all), 50 default-suite tasks and the first 50 tasks
# of the wide suite; the proposal audit on 50 proposals a window. The scoring samplers (ATR,
# its ablations, VDS) score 32 candidates a proposal, as the recipes do, but on pull-with
# 128: on its prior 0.3% of draws are feasible, and with 128 ATR's proposals were 5.3x as
# often feasible as Uniform's against 4.2x with 64 (docs/benchmarks.md, proposals-applicable).
eval_every: 1000
eval_episodes: 50
eval_sampled_episodes: 50
eval_wide_episodes: 50
applicable_targets: true
sampler_batch: 32
skills:
  place-onto:
    updates_per_success: 0.25
    policy:
      action_frame: objects
      heights: support
      initial_action: [0.0, 0.0, -0.02, 0.0, 0.0, 0.02]
      initial_std: 0.01
  pull-with:
    updates_per_success: 1
    sampler_batch: 128
    policy:
      action_frame: handle
      heights: reference
      initial_std: [0.03, 0.03, 0.01, 0.03, 0.03, 0.005]
  place-nextto:
    updates_per_success: 0.25
    policy:
      action_frame: corner
      heights: reference
      initial_std: 0.01
  push-under:
    updates_per_success: 1
    policy:
      action_frame: push
      heights: level
      initial_std: [0.03, 0.03, 0.01, 0.03, 0.03, 0.01]
