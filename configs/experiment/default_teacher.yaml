# Beyond the paper: quickstart_teacher.yaml (the Oracle as a privileged teacher, DAgger online, on
# cached features) at the paper's data budget on the default world, all four categories in one
# model: the Expert's N = 2000 offline trajectories, then 4000 online episodes (1000 per
# category, the paper's online budget), 50 per rollout, one epoch of 50 updates per rollout.
# Validation every 5th epoch under bf16 autocast, as the paper_cached preset.
#   activeview fit --config configs/experiment/default_teacher.yaml
seed_everything: 0
model:
  class_path: activeview.algorithms.dt.DecisionTransformerModule
  init_args:
    method: dt-online-expert
    entropy_weight: 0.1
    online_entropy_weight: 0.1
    teacher_weight: 1.0
    teacher_temperature: 0.1
    observation:
      rgb: {backbone: "cached:detector"}
      depth: {backbone: "cached:depth-grid"}
data:
  dataset: data/default
  behaviour: expert
  teacher: oracle
  buffer_size: 2000
  sampler: uniform
  batch_size: 32
  steps_per_epoch: 50
  val_episodes: 200
  val_batch_size: 200
online:
  start_epoch: 15
  episodes_per_rollout: 50
  max_episodes: 4000
  temperature: 1.0
trainer:
  gradient_clip_val: 1.0       # global gradient norm (the DT recipe)
  precision: bf16-mixed
  check_val_every_n_epoch: 5
  max_epochs: 95
evaluation:
  split: test
  episodes: 1000
tracking:
  experiment: default-teacher
