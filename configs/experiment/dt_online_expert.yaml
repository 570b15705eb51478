# DT-Online-Expert (the paper's method, Table I): offline training on the Expert's buffer, then
# online fine-tuning (Algorithm 1). One category per run, as in the paper's tables:
#   activeview fit --config configs/experiment/dt_online_expert.yaml --data.categories '[kitchen]'
# Sized for one category of the default world in about an hour on 2 CPU cores: 115 epochs of
# 50 steps at 0.59 s (scripts/bench_train.py) plus validation.
seed_everything: 0
model:
  class_path: activeview.training.dt_module.DecisionTransformerModule
  init_args:
    method: dt-online-expert
    entropy_weight: 0.1         # lambda of the offline stage (the paper)
    online_entropy_weight: 0.0  # Algorithm 1 trains the online stage with plain cross-entropy
data:
  dataset: data/default
  categories: [kitchen]
  behaviour: expert
  buffer_size: 2000
  steps_per_epoch: 50           # 0.59 s per step on 2 CPU cores (scripts/bench_train.py)
online:
  start_epoch: 15
  episodes_per_rollout: 10      # the paper
  max_episodes: 1000
trainer:
  gradient_clip_val: 1.0       # global gradient norm (the DT recipe)
  max_epochs: 115
evaluation:
  split: test
  episodes: 1000
tracking:
  experiment: dt-online-expert
