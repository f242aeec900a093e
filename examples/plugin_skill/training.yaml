# The recipe of the example plugin's shipped checkpoint (src/atr_push_nextto/push_nextto.pt);
# every field is a TrainConfig field. From atr-tamp's repository root, with the plugin
# installed (pip install -e examples/plugin_skill):
#   atr-train --skill push-nextto --sampler atr --seed 0 \
#             --config examples/plugin_skill/training.yaml --out runs/push-nextto
#   cp runs/push-nextto/policy.pt examples/plugin_skill/src/atr_push_nextto/push_nextto.pt
# The built-in push-under recipe's (skills/training_push_under.yaml) frame and heights:
# - the "edge" action frame: p_i's origin on i's back face, p_j's on the edge of j that
#   faces i, both axes along the line from i to j, so that a push that starts just behind
#   i and ends where i meets j is one constant whatever the sizes and poses;
# - "level" heights: p_j's height as the rise of the grasp point from p_i.
# It uses two aids, which summary.json and the checkpoint record: half the tasks come from
# the feasible-task generator (p_generator) and the scripted push acts in half of the
# episodes (scripted_warmup_iterations, scripted_fraction).
sampler: atr
iterations: 3000
eval_every: 500
eval_episodes: 20
eval_sampled_episodes: 20
typed_targets: true
p_generator: 0.5
updates_per_success: 2
scripted_warmup_iterations: 3000
scripted_fraction: 0.5
collect_workers: 1
policy:
  action_frame: edge
  heights: level
