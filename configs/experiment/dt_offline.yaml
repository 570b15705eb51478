# DT-Offline (Table I): the Decision Transformer trained on the Expert's buffer only.
seed_everything: 0
model:
  class_path: activeview.training.dt_module.DecisionTransformerModule
  init_args:
    method: dt-offline
    entropy_weight: 0.1
data:
  dataset: data/default
  categories: [kitchen]
  behaviour: expert
  buffer_size: 2000
  steps_per_epoch: 50           # 0.59 s per step on 2 CPU cores (scripts/bench_train.py)
online: null
trainer:
  gradient_clip_val: 1.0       # global gradient norm (the DT recipe)
  max_epochs: 15
evaluation:
  split: test
  episodes: 1000
tracking:
  experiment: dt-offline
