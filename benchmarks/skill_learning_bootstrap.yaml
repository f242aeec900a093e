# TrainConfig fields for benchmarks/skill_learning.py --config: the small-budget recipe.
# Each line deviates from the paper for a measured reason (docs/benchmarks.md, "Skill
# learning: why imitating successes lowered the success rate").
# Targets that fit the skill (the untyped prior gives no success at all at 1000 steps).
typed_targets: true
# Half the tasks from the feasible-task generator: 6% of typed prior tasks (1% for
# pull-with) are solvable even by the scripted oracle.
p_generator: 0.5
# At most two gradient steps per stored success: with a step of 128 every iteration on
# a few dozen successes, the mean fits their exploration noise.
updates_per_success: 2
# Data bootstrap: the scripted heuristic acts in half of the first 300 episodes.
scripted_warmup_iterations: 300
scripted_fraction: 0.5
# Horizontal offsets in the targets' frames (from the base toward i; along j's principal
# axis): the pull-with action that serves every hook pose is then one constant.
policy:
  action_frame: objects
