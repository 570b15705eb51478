# DT-Online-Expert (dt_online_expert.yaml, the paper's recipe) on cached features: the views
# are read as frozen encoders' features computed once per view (see quickstart_cached.yaml),
# the rest of the recipe unchanged. Beyond the paper: its DT trains its image encoders end to
# end; this one trains only projections of the cached features.
#   activeview fit --config configs/experiment/dt_online_expert_cached.yaml --data.categories '[kitchen]'
seed_everything: 0
model:
  class_path: activeview.algorithms.dt.DecisionTransformerModule
  init_args:
    method: dt-online-expert
    entropy_weight: 0.1         # lambda of the offline stage (the paper)
    online_entropy_weight: 0.0  # Algorithm 1 trains the online stage with plain cross-entropy
    observation:
      rgb: {backbone: "cached:detector"}
      depth: {backbone: "cached:depth-grid"}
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
  experiment: dt-online-expert-cached
