# The quickstart on cached features (issue 9): quickstart.yaml with the views read as frozen
# encoders' features, computed once per view into <dataset>/features/ (`activeview dataset
# features`, or on first use): RGB as the shipped detector's pooled neck and class heatmaps
# (cached:detector, 992 values), depth as an 8x8 grid of mean and nearest depth
# (cached:depth-grid, 128). Only small projections are trained on them; no pixels are read.
# Everything else is quickstart.yaml's, so the two compare at the same batch and budget.
seed_everything: 0
model:
  class_path: activeview.algorithms.dt.DecisionTransformerModule
  init_args:
    method: dt-online-expert
    entropy_weight: 0.1
    online_entropy_weight: 0.1
    observation:
      rgb: {backbone: "cached:detector"}
      depth: {backbone: "cached:depth-grid"}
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
  experiment: quickstart-cached
