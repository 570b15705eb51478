# Beyond the paper, this project's best recipe (issue: the paper's effect):
# default_60_teacher_rtg.yaml (the Oracle as a privileged teacher whose labels follow the
# return-to-go, on the 60-training-plan world) with twice the paper's online budget: 8000 online
# episodes (160 DAgger rollouts of 50, one epoch of 50 updates after each; 8750 updates).
# It is the `return-following-8000-online-episodes` row of configs/ablation/default_60_rtg.yaml,
# where its 3 seeds were measured (README, *The paper's effect on the default world*).
#   activeview dataset build --world configs/world/default_60.yaml --out data/default_60 --workers 2
#   activeview fit --config configs/experiment/default_60_teacher_rtg_8000.yaml
seed_everything: 0
model:
  class_path: activeview.algorithms.dt.DecisionTransformerModule
  init_args:
    method: dt-online-expert
    entropy_weight: 0.1
    online_entropy_weight: 0.1
    teacher_weight: 1.0
    teacher_temperature: 0.1
    teacher_conditioning: return
    return_relabel: 1.0
    observation:
      rgb: {backbone: "cached:detector"}
      depth: {backbone: "cached:depth-grid"}
data:
  dataset: data/default_60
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
  max_episodes: 8000
  temperature: 1.0
trainer:
  gradient_clip_val: 1.0       # global gradient norm (the DT recipe)
  precision: bf16-mixed
  check_val_every_n_epoch: 5
  max_epochs: 175
evaluation:
  split: test
  episodes: 1000
tracking:
  experiment: default-60-teacher-rtg-8000
