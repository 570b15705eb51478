# CQL-SAC-Online (Table I, offline RL with online training): CQL-SAC-Offline's 15 epochs on the
# Expert's buffer (N = 2000), then DT-Online-Expert's online stage: 1000 episodes, 10 per
# rollout, sampled from the actor, FIFO-replacing the oldest in the replay buffer, one epoch per
# rollout. The CQL regulariser stays on (alpha 1) online. Otherwise as cql_sac_offline.yaml.
seed_everything: 0
model:
  class_path: activeview.algorithms.sac.SACModule
  init_args:
    method: cql-sac-online
    actor_learning_rate: 3.0e-4
    critic_learning_rate: 3.0e-4
    alpha_learning_rate: 3.0e-4
    gamma: 0.99
    tau: 0.005
    target_update_every: 1
    initial_alpha: 1.0
    target_entropy_scale: 0.89
    cql_alpha: 1.0
    online_cql_alpha: null      # = cql_alpha
data:
  dataset: data/default
  categories: [kitchen]
  behaviour: expert
  buffer_size: 2000
  batch_size: 320
  sampler: uniform
online:
  start_epoch: 15
  episodes_per_rollout: 10
  max_episodes: 1000
  temperature: 1.0
trainer:
  max_epochs: 115
evaluation:
  split: test
  episodes: 1000
tracking:
  experiment: cql-sac-online
