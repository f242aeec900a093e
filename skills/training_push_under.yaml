# The recipe of the latest push-under candidate; every field is a TrainConfig field. It is
# not shipped: it meets the single-step bar (0.82 and 0.78 on 50 + 50 episodes) and the
# main command reaches its goal with it, but under --policy auto unstack_and_store falls
# to 45% of 100 seeds (docs/benchmarks.md, "Why the container-weighted run loses
# unstack_and_store"). Reproduce it with
#   atr-train --skill push-under --sampler atr --seed 0 \
#             --config skills/training_push_under.yaml --out runs/shipped/push-under
# skills/training.yaml's recipe with these changes (docs/benchmarks.md measures them):
# - the "edge" action frame: p_i's origin on i's back face, p_j's on the edge of rack j
#   that faces i, both axes along the line from i to j, so that where a push starts and
#   how deep it ends do not depend on the objects' sizes;
# - the scripted warm-up on half of the first 6000 of 9000 iterations: the scripted
#   pushes are precise to a centimetre and the policy's exploration seldom is;
# - generator_container_chance 0.5: in half the generated scenes a container, so that
#   about a third of the generated tasks push one (1 in 9 at the generator's own 0.15);
#   salt_in_container pushes a filled container every time;
# - a worker process collecting beside learning (two cores).
sampler: atr
iterations: 9000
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
policy:
  action_frame: edge
