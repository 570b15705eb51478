# CQL-SAC-Offline (Table I, offline RL): discrete SAC with the CQL(H) regulariser (Kumar et al.
# 2020, alpha 1) on both critics, trained on the Expert's buffer only: DT-Offline's data
# (N = 2000 Expert episodes) and epochs (15), a Markov actor and critics (the current
# observation and step, no history) with the DT's observation encoders. gamma 0.99, Adam 3e-4,
# automatic temperature towards 0.89 * log 7, Polyak targets (tau 0.005), 320 transitions per
# batch (the DT's 32 windows x K = 10), uniform replay.
seed_everything: 0
model:
  class_path: activeview.algorithms.sac.SACModule
  init_args:
    method: cql-sac-offline
    actor_learning_rate: 3.0e-4
    critic_learning_rate: 3.0e-4
    alpha_learning_rate: 3.0e-4
    gamma: 0.99
    tau: 0.005
    target_update_every: 1
    initial_alpha: 1.0
    target_entropy_scale: 0.89
    cql_alpha: 1.0
data:
  dataset: data/default
  categories: [kitchen]
  behaviour: expert
  buffer_size: 2000
  batch_size: 320
  sampler: uniform
online: null
trainer:
  max_epochs: 15
evaluation:
  split: test
  episodes: 1000
tracking:
  experiment: cql-sac-offline
