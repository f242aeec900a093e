# skills/training.yaml's recipe with a mixture of four Gaussians in the policy's action
# head, for place-nextto: its successful actions put i on one of four sides of j, and a
# single Gaussian fitted to them lets go on j itself (docs/benchmarks.md).
#   atr-train --skill place-nextto --sampler atr --seed 0 \
#             --config skills/training_place_nextto.yaml --out runs/shipped/place-nextto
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
  components: 4
