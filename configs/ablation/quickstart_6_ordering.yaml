# The paper's ordering for make quickstart's recipe (issue: the paper's effect):
# quickstart_teacher_rtg.yaml on the 6-plan quickstart world after the Expert's buffer
# (DT-Online-Expert, whose offline stage is DT-Offline) and after a Random policy's
# (DT-Online-Random), 3 seeds, the same 1000 test episodes as configs/ablation/quickstart_6.yaml
# (its plain-teacher rows are the same comparison for quickstart_teacher.yaml):
#   activeview dataset build --world configs/world/quickstart_6.yaml --out data/quickstart_6 --workers 2
#   activeview ablation --config configs/ablation/quickstart_6_ordering.yaml --out reports/quickstart_6_ordering
dataset: data/quickstart_6
experiment: ablation-quickstart-6
workers: 2
seeds: [0, 1, 2]
levers:
  return-following-expert:
    config: configs/experiment/quickstart_teacher_rtg.yaml
    note: make quickstart's recipe as it is
  return-following-random:
    config: configs/experiment/quickstart_teacher_rtg.yaml
    baseline: return-following-expert
    overrides:
      model.init_args.method: dt-online-random
      data.behaviour: random
    note: the same recipe after a Random policy's buffer
