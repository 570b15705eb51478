# Data diversity at the quickstart's budget (issue: the paper's effect, its quickstart item):
# quickstart_teacher.yaml on configs/world/quickstart_6.yaml, twice the quickstart's training
# plans per category (6 instead of 3) and its own validation and test plans, so the test rows
# play the same 1000 episodes as the rows of the same names (less the suffix) of
# configs/ablation/quickstart_buffer.yaml. The recipe after the Expert's buffer
# (DT-Online-Expert) and after a Random policy's (DT-Online-Random), with the teacher and
# without it (the paper's labels), and the return-following teacher with its control. 3 seeds:
#   activeview dataset build --world configs/world/quickstart_6.yaml --out data/quickstart_6 --workers 2
#   activeview ablation --config configs/ablation/quickstart_6.yaml --out reports/quickstart_6
dataset: data/quickstart_6
experiment: ablation-quickstart-6
workers: 2
seeds: [0, 1, 2]
levers:
  teacher-1-expert-6-plans:
    config: configs/experiment/quickstart_teacher.yaml
    note: quickstart_teacher.yaml as it is, on 6 training plans per category
  teacher-1-random-6-plans:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: teacher-1-expert-6-plans
    overrides:
      model.init_args.method: dt-online-random
      data.behaviour: random
    note: the same recipe after a Random policy's buffer
  teacher-0-expert-6-plans:
    config: configs/experiment/quickstart_teacher.yaml
    overrides:
      model.init_args.teacher_weight: 0.0
    note: no teacher (the paper's labels, uniform windows), after the Expert's buffer
  teacher-0-random-6-plans:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: teacher-0-expert-6-plans
    overrides:
      model.init_args.teacher_weight: 0.0
      model.init_args.method: dt-online-random
      data.behaviour: random
    note: no teacher after a Random policy's buffer
  return-following-6-plans:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: teacher-1-expert-6-plans
    overrides:
      model.init_args.teacher_conditioning: return
      model.init_args.return_relabel: 1.0
    note: the teacher's labels follow each step's return-to-go, every window asking for a return uniform in [0, T] (the default world's best recipe's labels)
  redrawn-returns-control-6-plans:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: return-following-6-plans
    overrides:
      model.init_args.return_relabel: 1.0
    note: every window's return redrawn, the labels ignoring it (the return-to-go carries no information); the control of return-following
# The same rows on the quickstart world's 3 training plans, on the same test episodes.
compare:
  teacher-1-expert-6-plans: {ablation: configs/ablation/quickstart_buffer.yaml, row: teacher-1-expert}
  teacher-1-random-6-plans: {ablation: configs/ablation/quickstart_buffer.yaml, row: teacher-1-random}
  teacher-0-expert-6-plans: {ablation: configs/ablation/quickstart_buffer.yaml, row: teacher-0-expert}
  teacher-0-random-6-plans: {ablation: configs/ablation/quickstart_buffer.yaml, row: teacher-0-random}
