# Seconds-long DT-Online-Expert on the tiny world (configs/world/tiny.yaml), for the test suite:
# one offline epoch, then two online epochs of 4 rollouts each. The tests pass the dataset and
# the tracking root: --data.dataset <dir> --tracking.root <dir>.
seed_everything: 0
model:
  class_path: activeview.algorithms.dt.DecisionTransformerModule
  init_args:
    method: dt-online-expert
    dt: {n_layer: 1, n_embd: 32}
    observation:
      rgb: {image_size: 16, channels: [8, 16], features: 32}
      depth: {image_size: 16, channels: [8, 16], features: 32}
      target: {hidden: 16, features: 16}
      channels_last: false   # NCHW, as the small 32 px quickstart encoders
    warmup_steps: 2
data:
  dataset: data/tiny
  behaviour: expert
  buffer_size: 64
  batch_size: 8
  steps_per_epoch: 3
  val_episodes: 20
  val_batch_size: 20
  cache_dir: null
online:
  start_epoch: 1
  episodes_per_rollout: 4
  max_episodes: 8
trainer:
  gradient_clip_val: 1.0       # global gradient norm (the DT recipe)
  max_epochs: 3
  accelerator: cpu
  devices: 1
  enable_progress_bar: false
  enable_model_summary: false
  log_every_n_steps: 1
evaluation:
  split: test
  episodes: 20
tracking:
  experiment: tiny
