# Smoke reproduction: every method of Table I x 4 categories x 1 seed, plus Table II's ablation
# of DT-Online-Expert, on the quickstart world, within about 45 minutes on 2 CPU cores:
#   make quickstart    # builds data/quickstart if missing
#   activeview reproduce --preset smoke --out reports/smoke
# 40 Table I fits + 12 ablation fits, 2 at a time with 1 torch thread each. The budgets below
# are a tenth of the paper's (100 online episodes instead of 1000, a 500-episode buffer instead
# of 2000, 20 updates per epoch, 32 px image encoders, 200 test episodes): enough to exercise
# every method end to end, not to rank them. The paper preset has the paper's budgets.
# Sizing (2 workers x 1 thread): two timed quickstart fits with these budgets, living_room (the
# largest category) side by side: DT-Online-Expert 60 s of CPU, CQL-SAC-Online (the costliest
# method) 121 s. The first 7.5 minutes of a smoke run (12 reference runs, then REINFORCE, DQN and
# SAC on the 4 categories, while another training shared the 2 cores) took 34-41 s per
# REINFORCE fit, 93-97 s per DQN fit and 178-185 s per SAC fit. Projecting the remaining 38
# fits from those gives about 39 minutes under that load, about 28 on idle cores.
dataset: data/quickstart
experiment: reproduce-smoke
tracking_root: mlruns
workers: 2
methods: [random, expert, reinforce, dqn, sac, cql-dqn-offline, cql-sac-offline, dt-offline,
          cql-dqn-online, cql-sac-online, dt-online-random, dt-online-expert, oracle]
categories: [bathroom, bedroom, kitchen, living_room]
seeds: [0]
ablation:
  method: dt-online-expert
  variants: [rgb+depth, without-rgb, without-depth, without-both]
evaluation: {split: test, episodes: 200, seed: 0}
bootstrap: {reps: 2000, seed: 0}
overrides:
  all:
    model.init_args.observation.rgb.image_size: 32
    model.init_args.observation.rgb.channels: [16, 32, 64]
    model.init_args.observation.depth.image_size: 32
    model.init_args.observation.depth.channels: [16, 32, 64]
    model.init_args.observation.channels_last: false   # NCHW is faster at 32 px
    data.buffer_size: 500
    data.steps_per_epoch: 20
    data.val_episodes: 50
    data.val_batch_size: 50
    trainer.enable_progress_bar: false
    trainer.enable_model_summary: false
  # Same interaction and update budget for all: 16 DT windows of K = 10 steps per batch are the
  # 160 transitions of a Markov batch; 4 offline epochs, then 10 rollouts of 10 episodes.
  dt-offline: {data.batch_size: 16, trainer.max_epochs: 4}
  dt-online-random:
    {data.batch_size: 16, online.start_epoch: 4, online.max_episodes: 100, trainer.max_epochs: 14}
  dt-online-expert:
    {data.batch_size: 16, online.start_epoch: 4, online.max_episodes: 100, trainer.max_epochs: 14}
  cql-dqn-offline: {data.batch_size: 160, trainer.max_epochs: 4}
  cql-sac-offline: {data.batch_size: 160, trainer.max_epochs: 4}
  cql-dqn-online:
    {data.batch_size: 160, online.start_epoch: 4, online.max_episodes: 100, trainer.max_epochs: 14}
  cql-sac-online:
    {data.batch_size: 160, online.start_epoch: 4, online.max_episodes: 100, trainer.max_epochs: 14}
  # From scratch: one epoch on the Random buffer, then the 10 rollouts.
  dqn:
    data.batch_size: 160
    online.max_episodes: 100
    trainer.max_epochs: 11
    model.init_args.exploration_epochs: 5   # epsilon decays over the first half, as in dqn.yaml
  sac: {data.batch_size: 160, online.max_episodes: 100, trainer.max_epochs: 11}
  # On-policy: the buffer is the latest rollout only (reinforce.yaml), one update per epoch.
  reinforce:
    {data.buffer_size: 10, data.steps_per_epoch: 1, online.max_episodes: 100, trainer.max_epochs: 11}
