# Is the Expert's buffer still needed once the Oracle teaches? (issue: the paper's effect, its
# ordering DT-Online-Expert > DT-Offline > DT-Online-Random.) The best recipe at the paper's budget
# (default_60_teacher_rtg.yaml) after the Expert's 2000 trajectories (DT-Online-Expert) and after a
# Random policy's (DT-Online-Random), the second compared with the first on the same 1000 episodes
# per protocol (its paired difference); each row's offline stage (DT-Offline of its buffer) is in
# ablation_test_offline.md. The file shares its MLflow experiment with
# configs/ablation/default_60_observation.yaml, whose `return-following` row is this file's first:
# the same lever name, config and arguments, so those three fits are reused, not run again.
#   activeview dataset build --world configs/world/default_60.yaml --out data/default_60 --workers 2
#   activeview ablation --config configs/ablation/default_60_buffer.yaml --out reports/default_60_buffer
dataset: data/default_60
experiment: default-60-observation
workers: 2
seeds: [0, 1, 2]
levers:
  return-following:
    config: configs/experiment/default_60_teacher_rtg.yaml
    note: DT-Online-Expert, the best recipe at the paper's budget after the Expert's buffer
  dt-online-random:
    config: configs/experiment/default_60_teacher_rtg.yaml
    baseline: return-following
    overrides:
      model.init_args.method: dt-online-random
      data.behaviour: random
    note: the same recipe after 2000 Random-policy trajectories instead of the Expert's (the paper's DT-Online-Random, with the teacher)
