# The runs of benchmarks/proposals.py: the paper's regime (no aids), the prior's own targets
# (typed, not conditioned on the action applying), the samplers' default settings. Top-level
# fields go to every run; `skills:` adds each skill's own (the action frame its shipped
# recipe learns in, so that the policy has successes to give V).
eval_every: 500
eval_episodes: 20
eval_sampled_episodes: 20
updates_per_success: 0.25
# Audit every proposal (the audit is a measurement: training is the same at any value), so
# that a window of Uniform's, one feasible proposal in ten or fewer, still holds enough
# feasible ones for the diversity figures.
audit_proposals: 500
skills:
  place-onto:
    policy:
      action_frame: objects
      heights: support
      initial_action: [0.0, 0.0, -0.02, 0.0, 0.0, 0.02]
      initial_std: 0.01
  pull-with:
    policy:
      action_frame: handle
      heights: reference
      initial_std: 0.01
