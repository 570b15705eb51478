# DT-Online-Random (Table I): as DT-Online-Expert, but the offline buffer is rolled out by the
# Random policy, so everything the policy learns beyond chance comes from the online stage.
seed_everything: 0
model:
  class_path: activeview.training.dt_module.DecisionTransformerModule
  init_args:
    method: dt-online-random
    entropy_weight: 0.1
    online_entropy_weight: 0.0
data:
  dataset: data/default
  categories: [kitchen]
  behaviour: random
  buffer_size: 2000
  steps_per_epoch: 50           # 0.59 s per step on 2 CPU cores (scripts/bench_train.py)
online:
  start_epoch: 15
  episodes_per_rollout: 10
  max_episodes: 1000
trainer:
  gradient_clip_val: 1.0       # global gradient norm (the DT recipe)
  max_epochs: 115
evaluation:
  split: test
  episodes: 1000
tracking:
  experiment: dt-online-random
