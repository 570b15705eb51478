# CQL-DQN-Online (Table I, offline RL with online training): CQL-DQN-Offline's 15 epochs on the
# Expert's buffer (N = 2000), then DT-Online-Expert's online stage: 1000 episodes, 10 per
# rollout, FIFO-replacing the oldest in the replay buffer, one epoch per rollout. The CQL
# regulariser stays on (alpha 1) online. Rollouts are epsilon-greedy at 0.05 (the pre-trained
# greedy policy with DQN's final exploration rate). Otherwise as cql_dqn_offline.yaml.
seed_everything: 0
model:
  class_path: activeview.algorithms.dqn.DQNModule
  init_args:
    method: cql-dqn-online
    learning_rate: 3.0e-4
    gamma: 0.99
    tau: 0.005
    target_update_every: 1
    double_q: false
    loss: huber
    cql_alpha: 1.0
    online_cql_alpha: null      # = cql_alpha
    epsilon_end: 0.05
    exploration_epochs: 0       # epsilon_end throughout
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
  temperature: 1.0              # > 0: epsilon-greedy
trainer:
  max_epochs: 115
evaluation:
  split: test
  episodes: 1000
tracking:
  experiment: cql-dqn-online
