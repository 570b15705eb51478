# Beyond the paper's budget (issue: the paper's effect): the best recipe,
# configs/experiment/default_60_teacher_rtg.yaml, with twice the online episodes (and so twice the
# updates), or twice the updates on the same episodes, which tells more data from more gradient
# steps. Rows of configs/ablation/default_60.yaml compare on the same 1000 test episodes:
#   activeview dataset build --world configs/world/default_60.yaml --out data/default_60 --workers 2
#   activeview ablation --config configs/ablation/default_60_budget.yaml --out reports/default_60_budget
dataset: data/default_60
experiment: default-60-budget
workers: 2
seeds: [0, 1, 2]
levers:
  return-following-8000-online-episodes:
    config: configs/experiment/default_60_teacher_rtg.yaml
    overrides:
      online.max_episodes: 8000
      trainer.max_epochs: 175
    note: 8000 online episodes (160 rollouts of 50, one epoch of 50 updates each), twice the paper's; 8750 updates
  return-following-100-updates-per-rollout:
    config: configs/experiment/default_60_teacher_rtg.yaml
    overrides:
      data.steps_per_epoch: 100
    note: the paper's 4000 online episodes, 100 updates per epoch instead of 50; 9500 updates
