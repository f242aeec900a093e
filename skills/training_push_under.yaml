# The recipe of the shipped push-under checkpoint (skills/push_under.pt); every field is a
# TrainConfig field. Reproduce it with
#   atr-train --skill push-under --sampler atr --seed 0 \
#             --config skills/training_push_under.yaml --out runs/shipped/push-under
#   cp runs/shipped/push-under/policy.pt skills/push_under.pt
# The shipped file is the policy at iteration 6000 of a run of this recipe continued to
# 9000 (the run is the same up to 6000: nothing in it depends on the total); on 50 + 50
# episodes it reaches 0.82 / 0.82 at 6000 and 0.72 / 0.72 at 9000 (docs/benchmarks.md).
# benchmarks/aided_pull_with.yaml's recipe with these changes (docs/benchmarks.md measures them):
# - the "edge" action frame: p_i's origin on i's back face, p_j's on the edge of rack j
#   that faces i, both axes along the line from i to j, so that where a push starts and
#   how deep it ends do not depend on the objects' sizes;
# - "level" heights: p_j's height as the rise of the grasp point from p_i, so that a
#   level push is 0 whatever the two objects' heights;
# - the scripted warm-up on half of all 6000 iterations: the scripted pushes are precise
#   to a centimetre and the policy's exploration seldom is;
# - generator_container_chance 0.5: in half the generated scenes a container, so that
#   about a third of the generated tasks push one (1 in 9 at the generator's own 0.15);
#   salt_in_container pushes a filled container every time;
# - a worker process collecting beside learning (two cores).
sampler: atr
iterations: 6000
eval_every: 1000
eval_episodes: 20
eval_sampled_episodes: 20
typed_targets: true
p_generator: 0.5
generator_container_chance: 0.5
updates_per_success: 2
scripted_warmup_iterations: 6000
scripted_fraction: 0.5
collect_workers: 1
# Queue each job after learning from the last episode, as when this checkpoint was
# trained, so that this file still reproduces it (see TrainConfig.collect_ahead).
collect_ahead: false
policy:
  action_frame: edge
  heights: level
