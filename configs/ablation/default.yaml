# The default world (20 training plans per category), 3 seeds, the same 1000 test episodes:
#   activeview dataset build --world configs/world/default.yaml --out data/default --workers 2
#   activeview ablation --config configs/ablation/default.yaml --out reports/default
# Each fit computes the cached features on first use (about 6 minutes for 257,364 views here).
dataset: data/default
experiment: default-levers
workers: 2
seeds: [0, 1, 2]
levers:
  oracle-teacher:
    config: configs/experiment/quickstart_teacher.yaml
    note: quickstart_teacher.yaml as it is (its budget, all four categories in one model)
  oracle-teacher-val-target:
    config: configs/experiment/quickstart_teacher.yaml
    overrides: {evaluation.select_target_return: true}
    note: the same, evaluated at the first return-to-go that earns most on the val plans
  oracle-teacher-paper-budget:
    config: configs/experiment/default_teacher.yaml
    note: N = 2000 Expert trajectories, 4000 online episodes (the paper's 1000 per category)
  oracle-teacher-return-following:
    config: configs/experiment/quickstart_teacher.yaml
    overrides:
      model.init_args.teacher_conditioning: return
      model.init_args.return_relabel: 1.0
    note: labels softmax(-|Q* - g| / 0.1) for each step's return-to-go g, every window asking for a return uniform in [0, T]
  oracle-teacher-return-following-paper-budget:
    config: configs/experiment/default_teacher.yaml
    overrides:
      model.init_args.teacher_conditioning: return
      model.init_args.return_relabel: 1.0
    note: return-following labels at the paper's budget (N = 2000, 4000 online episodes)
