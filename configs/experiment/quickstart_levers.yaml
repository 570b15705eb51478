# A lever bundle beyond the paper, for ablation against quickstart.yaml (not a default): the
# quickstart run plus augmentation of the training views and a learned entropy temperature.
#   activeview fit --config configs/experiment/quickstart_levers.yaml
# - augmentation.shift 2: DrQ / RAD random shift, 2 px of the 32 px views (DrQ: 4 of 84), one
#   offset per window for RGB, depth and the target's boxes alike.
# - augmentation.color_jitter 0.2: brightness, contrast and saturation factors in [0.8, 1.2].
# - target_entropy 0.973 (= 0.5 * log 7, half the entropy of 7 uniform actions): the online
#   DT's learned lambda, offline and online, starting at entropy_weight 0.1; it replaces
#   online_entropy_weight, so the online stage keeps exploring without a hand-set lambda.
# online.target_return is left at the module's: on this world the DT ignores its return-to-go
# (see quickstart.yaml), so a higher exploration return would change nothing.
seed_everything: 0
model:
  class_path: activeview.algorithms.dt.DecisionTransformerModule
  init_args:
    method: dt-online-expert-levers
    entropy_weight: 0.1
    online_entropy_weight: 0.1
    target_entropy: 0.973
    augmentation: {shift: 2, color_jitter: 0.2}
    observation:
      rgb: {image_size: 32, channels: [16, 32, 64]}
      depth: {image_size: 32, channels: [16, 32, 64]}
      channels_last: false   # as quickstart.yaml
data:
  dataset: data/quickstart
  behaviour: expert
  buffer_size: 500
  sampler: return
  return_temperature: 0.5
  batch_size: 32
  steps_per_epoch: 25
  val_episodes: 100
  val_batch_size: 100
online:
  start_epoch: 12
  episodes_per_rollout: 50
  max_episodes: 1500
  temperature: 1.0
trainer:
  gradient_clip_val: 1.0       # global gradient norm (the DT recipe)
  max_epochs: 42
evaluation:
  split: test
  episodes: 1000
tracking:
  experiment: quickstart
