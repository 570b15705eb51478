# Data diversity (issue: the paper's effect): the teacher recipe at the paper's data budget on the
# default world with 60 training plans per category instead of 20 (configs/world/default_60.yaml).
# Its val and test plans are the default world's, so the rows compare with
# configs/ablation/default.yaml on the same unseen test plans. 3 seeds, the same 1000 test episodes:
#   activeview dataset build --world configs/world/default_60.yaml --out data/default_60 --workers 2
#   activeview ablation --config configs/ablation/default_60.yaml --out reports/default_60
dataset: data/default_60
experiment: default-60-levers
workers: 2
seeds: [0, 1, 2]
levers:
  oracle-teacher-paper-budget-60-plans:
    config: configs/experiment/default_teacher.yaml
    note: default_teacher.yaml (N = 2000, 4000 online episodes) on 60 training plans per category
  oracle-teacher-return-following-paper-budget-60-plans:
    config: configs/experiment/default_teacher.yaml
    baseline: oracle-teacher-paper-budget-60-plans
    overrides:
      model.init_args.teacher_conditioning: return
      model.init_args.return_relabel: 1.0
    note: the same with return-following labels, every window asking for a return uniform in [0, T]
  redrawn-returns-control-paper-budget-60-plans:
    config: configs/experiment/default_teacher.yaml
    baseline: oracle-teacher-paper-budget-60-plans
    overrides:
      model.init_args.return_relabel: 1.0
    note: every window's return redrawn, the labels ignoring it (the return-to-go carries no information); the control of return-following
