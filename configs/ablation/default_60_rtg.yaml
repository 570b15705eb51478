# Around the best recipe, configs/experiment/default_60_teacher_rtg.yaml (issue: the paper's
# effect): beyond the paper's budget, twice the online episodes (and so twice the updates); and
# DT-Online-Random, the same recipe after a Random policy's buffer instead of the Expert's (is the
# Expert's buffer still needed once the Oracle teaches?). The rows of
# configs/ablation/default_60.yaml compare on the same 1000 test episodes:
#   activeview dataset build --world configs/world/default_60.yaml --out data/default_60 --workers 2
#   activeview ablation --config configs/ablation/default_60_rtg.yaml --out reports/default_60_rtg
dataset: data/default_60
experiment: default-60-rtg
workers: 2
seeds: [0, 1, 2]
levers:
  return-following-8000-online-episodes:
    config: configs/experiment/default_60_teacher_rtg.yaml
    overrides:
      online.max_episodes: 8000
      trainer.max_epochs: 175
    note: 8000 online episodes (160 rollouts of 50, one epoch of 50 updates each), twice the paper's; 8750 updates
  dt-online-random:
    config: configs/experiment/default_60_teacher_rtg.yaml
    overrides:
      model.init_args.method: dt-online-random
      data.behaviour: random
    note: the best recipe after 2000 Random-policy trajectories instead of the Expert's (the paper's DT-Online-Random, with the teacher)
