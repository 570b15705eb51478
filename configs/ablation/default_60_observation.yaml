# The paper's Table II (ablation of the observation space) for this project's best recipe at the
# paper's budget (default_60_teacher_rtg.yaml: the return-following Oracle teacher, N = 2000 Expert
# trajectories, 4000 online episodes, 4750 updates) on 60 training plans per category: do the
# images pay off once the training plans are three times as many? configs/ablation/
# default_observation.yaml asks the same at the quickstart budget on 20 plans, where the target's
# boxes alone did as well as RGB and depth on unseen plans. 3 seeds, all four categories in one
# model, the same 1000 episodes per protocol as configs/ablation/default_60.yaml:
#   activeview dataset build --world configs/world/default_60.yaml --out data/default_60 --workers 2
#   activeview ablation --config configs/ablation/default_60_observation.yaml --out reports/default_60_observation
# Every variant keeps the target's part of the observation (its class, the detector's box of it
# and its visible box), as Table II's "w/o Both" keeps the target. The full observation (RGB + depth)
# is re-run here (it is also the 4750-update row of configs/ablation/default_60_budget.yaml), so
# that every row can be compared with it on the same episodes. The last two rows ask whether the
# best row, without RGB, keeps its lead at twice the online budget
# (default_60_teacher_rtg_8000.yaml, 8000 online episodes, 8750 updates). Each row names the row
# it differs from by one lever (its baseline), for a paired difference on the same episodes.
dataset: data/default_60
experiment: default-60-observation
workers: 2
seeds: [0, 1, 2]
levers:
  return-following:
    config: configs/experiment/default_60_teacher_rtg.yaml
    note: RGB (detector features), depth grid and target, the recipe as it is
  return-following-without-rgb:
    config: configs/experiment/default_60_teacher_rtg.yaml
    baseline: return-following
    overrides: {model.init_args.observation.rgb: null}
    note: no RGB features (depth grid and target)
  return-following-without-depth:
    config: configs/experiment/default_60_teacher_rtg.yaml
    baseline: return-following
    overrides: {model.init_args.observation.depth: null}
    note: no depth features (detector features and target)
  return-following-without-both:
    config: configs/experiment/default_60_teacher_rtg.yaml
    baseline: return-following
    overrides: {model.init_args.observation.rgb: null, model.init_args.observation.depth: null}
    note: the target's class and boxes only
  return-following-8000:
    config: configs/experiment/default_60_teacher_rtg_8000.yaml
    baseline: return-following
    note: the recipe with 8000 online episodes (160 rollouts of 50, 8750 updates)
  return-following-without-rgb-8000:
    config: configs/experiment/default_60_teacher_rtg_8000.yaml
    baseline: return-following-8000
    overrides: {model.init_args.observation.rgb: null}
    note: no RGB features, 8000 online episodes
