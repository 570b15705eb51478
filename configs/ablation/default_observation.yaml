# The paper's Table II (ablation of the observation space) on the default world, 3 seeds, for
# two recipes: the teacher recipe (quickstart_teacher.yaml: the Oracle's labels on the Expert's
# and the student's own states) and the paper's sampler without the teacher
# (quickstart_cached.yaml with data.sampler variance). Both at the quickstart budget (N = 500
# Expert trajectories, 1050 updates, 1500 online episodes) on the default world's 20 training
# plans per category, all four categories in one model, the same 1000 episodes per protocol:
#   activeview ablation --config configs/ablation/default_observation.yaml --out reports/default_observation
# A variant turns off cached image features; every variant keeps the target's part of the
# observation (its class, the detector's box of it and its visible box), as Table II's
# "w/o Both" keeps the target. The paper's sampler with RGB and depth is the
# `variance-sampler` row of configs/ablation/default_filtered_bc.yaml (the same config and seeds).
dataset: data/default
experiment: default-observation
workers: 2
seeds: [0, 1, 2]
levers:
  teacher-rgb+depth:
    config: configs/experiment/quickstart_teacher.yaml
    note: the teacher recipe as it is (cached detector features and depth grid)
  teacher-without-rgb:
    config: configs/experiment/quickstart_teacher.yaml
    overrides: {model.init_args.observation.rgb: null}
    note: no RGB features (depth grid and target)
  teacher-without-depth:
    config: configs/experiment/quickstart_teacher.yaml
    overrides: {model.init_args.observation.depth: null}
    note: no depth features (detector features and target)
  teacher-without-both:
    config: configs/experiment/quickstart_teacher.yaml
    overrides: {model.init_args.observation.rgb: null, model.init_args.observation.depth: null}
    note: the target's class and boxes only
  variance-without-rgb:
    config: configs/experiment/quickstart_cached.yaml
    overrides: {data.sampler: variance, model.init_args.observation.rgb: null}
    note: the paper's sampler, no RGB features
  variance-without-depth:
    config: configs/experiment/quickstart_cached.yaml
    overrides: {data.sampler: variance, model.init_args.observation.depth: null}
    note: the paper's sampler, no depth features
  variance-without-both:
    config: configs/experiment/quickstart_cached.yaml
    overrides: {data.sampler: variance, model.init_args.observation.rgb: null, model.init_args.observation.depth: null}
    note: the paper's sampler, the target's class and boxes only
