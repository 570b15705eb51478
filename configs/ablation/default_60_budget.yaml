# Data or gradient steps? (issue: the paper's effect.) The best recipe with 8000 online episodes
# (default_60_teacher_rtg_8000.yaml: 160 rollouts of 50, 8750 updates) beat the same recipe at the
# paper's 4000 (80 rollouts of 50, 4750 updates), but its run doubled both the episodes and the
# updates, and trained in float32 on an AVX2 CPU while the 4000-episode row trained under bf16 on
# an AMX CPU. These two rows, run on one machine in one precision, split the difference:
#   - the 8000-episode row's schedule (160 rollouts, one epoch of 50 updates after each: 8750
#     updates) with 25 episodes per rollout: the paper's 4000 episodes, twice the updates;
#   - the 4000-episode recipe as it is, re-measured beside it.
# The same 1000 test episodes as configs/ablation/default_60.yaml and default_60_rtg.yaml:
#   activeview dataset build --world configs/world/default_60.yaml --out data/default_60 --workers 2
#   activeview ablation --config configs/ablation/default_60_budget.yaml --out reports/default_60_budget
dataset: data/default_60
experiment: default-60-budget
workers: 2
seeds: [0, 1, 2]
levers:
  return-following-4000-episodes-8750-updates:
    config: configs/experiment/default_60_teacher_rtg.yaml
    baseline: return-following-4000-episodes-4750-updates
    overrides:
      online.episodes_per_rollout: 25
      trainer.max_epochs: 175
    note: the 8000-episode row's 160 rollouts and 8750 updates with 25 episodes per rollout, the paper's 4000 episodes
  return-following-4000-episodes-4750-updates:
    config: configs/experiment/default_60_teacher_rtg.yaml
    note: the best recipe at the paper's budget as it is (80 rollouts of 50, 4750 updates)
