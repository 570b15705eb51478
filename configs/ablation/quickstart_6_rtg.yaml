# Return-following labels on the 6-plan quickstart world with 6 seeds (issue: the paper's
# effect): configs/ablation/quickstart_6.yaml's plain teacher, return-following and
# redrawn-returns rows, whose 3 seeds left return-following's margin over its control one
# interval bound from 0. The same experiment and rows, so seeds 0-2 are that file's fits.
#   activeview ablation --config configs/ablation/quickstart_6_rtg.yaml --out reports/quickstart_6_rtg
dataset: data/quickstart_6
experiment: ablation-quickstart-6
workers: 2
seeds: [0, 1, 2, 3, 4, 5]
levers:
  teacher-1-expert-6-plans:
    config: configs/experiment/quickstart_teacher.yaml
    note: quickstart_teacher.yaml as it is, on 6 training plans per category
  return-following-6-plans:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: teacher-1-expert-6-plans
    overrides:
      model.init_args.teacher_conditioning: return
      model.init_args.return_relabel: 1.0
    note: the teacher's labels follow each step's return-to-go, every window asking for a return uniform in [0, T]
  redrawn-returns-control-6-plans:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: return-following-6-plans
    overrides:
      model.init_args.return_relabel: 1.0
    note: every window's return redrawn, the labels ignoring it (the return-to-go carries no information)
