# SAC (Table I, online RL): discrete SAC (Christodoulou 2019) with automatic temperature, a
# Markov actor and twin critics (the current observation and step, no history), learnt from
# scratch in the batched env. The interaction budget is DT-Online-Random's: a buffer of
# N = 2000 Random-policy episodes (the replay warm-up), then 1000 online episodes, 10 per
# rollout, FIFO-replacing the oldest. Same observation encoders as the DT. The paper states no
# SAC hyperparameters; the defaults (CleanRL's discrete SAC where it has one) are:
#   gamma 0.99, Adam 3e-4 for actor, critics and temperature, initial alpha 1, target entropy
#   0.89 * log 7, target critics by Polyak averaging (tau 0.005 every update), rollouts sampled
#   from the actor, 320 transitions per batch (the DT's 32 windows x K = 10), uniform replay.
#   activeview fit --config configs/experiment/sac.yaml --data.categories '[kitchen]'
seed_everything: 0
model:
  class_path: activeview.algorithms.sac.SACModule
  init_args:
    method: sac
    actor_learning_rate: 3.0e-4
    critic_learning_rate: 3.0e-4
    alpha_learning_rate: 3.0e-4
    gamma: 0.99
    tau: 0.005
    target_update_every: 1
    initial_alpha: 1.0
    target_entropy_scale: 0.89
    cql_alpha: 0.0
data:
  dataset: data/default
  categories: [kitchen]
  behaviour: random
  buffer_size: 2000
  batch_size: 320
  sampler: uniform
online:
  start_epoch: 1
  episodes_per_rollout: 10
  max_episodes: 1000
  temperature: 1.0              # the actor's own distribution
trainer:
  max_epochs: 101
evaluation:
  split: test
  episodes: 1000
tracking:
  experiment: sac
