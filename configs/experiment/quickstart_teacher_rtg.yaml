# Beyond the paper: quickstart_teacher.yaml with return-following labels, the labels of this
# project's best recipe (default_60_teacher_rtg.yaml). A step asking for return g is labelled
# softmax(-|Q* - g| / 0.1), the actions from which the Oracle would collect g, and every training
# window asks for a return drawn uniformly in [0, T] (return_relabel: 1), so the return-to-go is
# a command: the DT's reward rises with its target. At T (the evaluation's target) the labels are
# quickstart_teacher.yaml's wherever T is above the best Q*. Everything else is that file's.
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
  dataset: data/quickstart_6
  behaviour: expert
  teacher: oracle
  buffer_size: 500
  sampler: uniform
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
  experiment: quickstart-teacher-rtg
