# REINFORCE (Table I, online RL; the motion policy of Ammirato et al. 2017): a Markov actor (the
# current observation and step, no history) trained by Monte Carlo policy gradient from scratch
# in the batched env, with the online budget of DT-Online-Random: 1000 episodes, 10 per rollout.
# On-policy: the buffer holds one rollout (data.buffer_size = online.episodes_per_rollout), so
# each epoch takes one gradient step on the 10 episodes the current policy has just played
# (drawn with replacement, like every buffer sample) and the next rollout replaces them. Epoch 0
# trains on 10 Random-policy episodes, close to the untrained actor's own near-uniform policy.
# It cannot use the 2000 off-policy episodes the off-policy methods start from. The paper states
# no hyperparameters; the defaults are gamma 0.99, Adam 1e-3 (only 101 updates in the budget),
# the per-step mean return-to-go as baseline, normalised advantages, entropy bonus 0.01.
#   activeview fit --config configs/experiment/reinforce.yaml --data.categories '[kitchen]'
seed_everything: 0
model:
  class_path: activeview.algorithms.reinforce.ReinforceModule
  init_args:
    method: reinforce
    learning_rate: 1.0e-3
    gamma: 0.99
    baseline: per_step_mean
    normalize: true
    entropy_weight: 0.01
data:
  dataset: data/default
  categories: [kitchen]
  behaviour: random
  buffer_size: 10               # = online.episodes_per_rollout: the latest rollout only
  batch_size: 10
  steps_per_epoch: 1
  sampler: uniform
online:
  start_epoch: 1
  episodes_per_rollout: 10
  max_episodes: 1000
  temperature: 1.0              # the actor's own distribution (on-policy)
trainer:
  max_epochs: 101
evaluation:
  split: test
  episodes: 1000
tracking:
  experiment: reinforce
