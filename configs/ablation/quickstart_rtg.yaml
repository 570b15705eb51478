# Return-following teacher labels on the quickstart world (issue: the paper's effect, a DT steered
# by its return-to-go): the Oracle teacher as quickstart_teacher.yaml, then its labels following
# each step's return-to-go g (softmax(-|Q* - g| / 0.1)) with every window, or half of them, asking
# for a return uniform in [0, T]; the control redraws every window's return while the labels ignore
# it (the return-to-go then carries no information). 3 seeds, the same 1000 test episodes. Regenerate with
#   activeview ablation --config configs/ablation/quickstart_rtg.yaml --out reports/ablation_rtg
dataset: data/quickstart
experiment: ablation-quickstart-rtg
workers: 2
seeds: [0, 1, 2]
levers:
  oracle-teacher:
    config: configs/experiment/quickstart_teacher.yaml
    note: quickstart_teacher.yaml as it is; its labels ignore the return-to-go
  return-following:
    config: configs/experiment/quickstart_teacher.yaml
    overrides:
      model.init_args.teacher_conditioning: return
      model.init_args.return_relabel: 1.0
    note: labels follow each step's return-to-go; every window asks for a return uniform in [0, T]
  return-following-half:
    config: configs/experiment/quickstart_teacher.yaml
    overrides:
      model.init_args.teacher_conditioning: return
      model.init_args.return_relabel: 0.5
    note: the same with half the windows keeping the returns their trajectories collected
  redrawn-returns-control:
    config: configs/experiment/quickstart_teacher.yaml
    overrides:
      model.init_args.return_relabel: 1.0
    note: every window's return redrawn, the labels ignoring it; is a gain the labels' or the redrawn returns'?
