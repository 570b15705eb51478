# Beyond the paper, this project's best recipe (issue: the paper's effect): DT-Online-Expert with the
# Oracle as a privileged teacher whose labels follow the return-to-go, at the paper's data budget, on
# the default world with 60 training plans per category (configs/world/default_60.yaml; its val and
# test plans are the default world's). default_teacher.yaml plus:
#   - teacher_conditioning: return: a step asking for return g is labelled softmax(-|Q* - g| / 0.1),
#     the actions from which the Oracle would collect g (the plain teacher's labels where g is at
#     least the best Q*), so the return-to-go is a command;
#   - return_relabel: 1: every training window asks for a return drawn uniformly in [0, T].
# On the unseen test plans, 3 seeds: 1.41x the Expert [1.31, 1.52], failure rate 0.53x (README).
#   activeview dataset build --world configs/world/default_60.yaml --out data/default_60 --workers 2
#   activeview fit --config configs/experiment/default_60_teacher_rtg.yaml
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
  experiment: default-60-teacher-rtg
