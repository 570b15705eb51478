# Why is make quickstart's offline stage weaker with return-following labels? (issue: the paper's
# effect.) On the same Expert buffer and states, the offline stage of quickstart_teacher_rtg.yaml
# reaches 0.74x the Expert on the test plans against 0.91x for quickstart_teacher.yaml's (the
# make quickstart runs of both), and no target above T recovers it (README). One reading: with
# every window's return redrawn in [0, T], only the windows asking for at least the best Q* carry
# the plain teacher's labels, so at T the student has learnt from part of its updates, and more
# updates would close the gap. These rows train the two recipes offline only (online: null) for
# the offline stage's 12 epochs of 25 updates and for 42 (the whole fit's epochs), and the
# return-following recipe with half its windows redrawn (return_relabel: 0.5), 3 seeds, the same
# 1000 episodes per protocol as the other quickstart_6 ablations.
#   activeview ablation --config configs/ablation/quickstart_6_offline.yaml --out reports/quickstart_6_offline
dataset: data/quickstart_6
experiment: ablation-quickstart-6-offline
workers: 2
seeds: [0, 1, 2]
levers:
  plain-300:
    config: configs/experiment/quickstart_teacher.yaml
    overrides:
      model.init_args.method: dt-offline
      online: null
      trainer.max_epochs: 12
    note: the plain teacher's offline stage (300 updates)
  return-following-300:
    config: configs/experiment/quickstart_teacher_rtg.yaml
    baseline: plain-300
    overrides:
      model.init_args.method: dt-offline
      online: null
      trainer.max_epochs: 12
    note: make quickstart's offline stage (300 updates)
  return-following-300-half-redrawn:
    config: configs/experiment/quickstart_teacher_rtg.yaml
    baseline: return-following-300
    overrides:
      model.init_args.method: dt-offline
      model.init_args.return_relabel: 0.5
      online: null
      trainer.max_epochs: 12
    note: the same with half the windows' returns redrawn
  plain-1050:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: plain-300
    overrides:
      model.init_args.method: dt-offline
      online: null
      trainer.max_epochs: 42
    note: the plain teacher offline for 1050 updates
  return-following-1050:
    config: configs/experiment/quickstart_teacher_rtg.yaml
    baseline: plain-1050
    overrides:
      model.init_args.method: dt-offline
      online: null
      trainer.max_epochs: 42
    note: return-following offline for 1050 updates
