# DQN (Table I, online RL): a Markov Q-network (the current observation and step, no history)
# learnt from scratch in the batched env. The interaction budget is DT-Online-Random's: a buffer
# of N = 2000 Random-policy episodes (the replay warm-up), then 1000 online episodes, 10 per
# rollout, FIFO-replacing the oldest. Same observation encoders as the DT (model.observation
# left at its defaults in both). The paper states no DQN hyperparameters; the defaults are:
#   gamma 0.99, Adam 3e-4, Huber TD loss, target network by Polyak averaging (tau 0.005 every
#   update), epsilon-greedy rollouts from 1.0 (epoch 0) to 0.05 at epoch 50 (CleanRL: the
#   first half of training), 320 transitions per batch (the DT's 32 windows x K = 10 steps),
#   uniform replay (the variance sampler is the DT's own).
#   activeview fit --config configs/experiment/dqn.yaml --data.categories '[kitchen]'
seed_everything: 0
model:
  class_path: activeview.algorithms.dqn.DQNModule
  init_args:
    method: dqn
    learning_rate: 3.0e-4
    gamma: 0.99
    tau: 0.005
    target_update_every: 1
    double_q: false             # Mnih et al. 2013's target
    loss: huber
    cql_alpha: 0.0
    epsilon_start: 1.0
    epsilon_end: 0.05
    exploration_epochs: 50
data:
  dataset: data/default
  categories: [kitchen]
  behaviour: random
  buffer_size: 2000
  batch_size: 320
  sampler: uniform
online:
  start_epoch: 1                # epoch 0 trains on the Random buffer, then one epoch per rollout
  episodes_per_rollout: 10
  max_episodes: 1000
  temperature: 1.0              # > 0: epsilon-greedy at the scheduled epsilon
trainer:
  max_epochs: 101
evaluation:
  split: test
  episodes: 1000
tracking:
  experiment: dqn
