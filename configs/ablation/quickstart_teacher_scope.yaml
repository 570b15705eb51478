# Where the teacher labels, against the recipe that labels every window (issue: the paper's
# effect): the Expert-buffer rows of configs/ablation/quickstart_buffer.yaml, each paired with
# quickstart_teacher.yaml on the same episodes. The same experiment, so its finished fits are
# reused (run quickstart_buffer.yaml first, or this trains them).
#   activeview ablation --config configs/ablation/quickstart_teacher_scope.yaml --out reports/quickstart_teacher_scope
dataset: data/quickstart
experiment: ablation-quickstart-buffer
workers: 2
seeds: [0, 1, 2]
levers:
  teacher-1-expert:
    config: configs/experiment/quickstart_teacher.yaml
    note: quickstart_teacher.yaml as it is, the teacher on every window
  online-teacher-expert:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: teacher-1-expert
    overrides:
      model.init_args.teacher_weight: 0.0
      model.init_args.online_teacher_weight: 1.0
    note: the paper's labels offline, the teacher's alone online
  rollouts-teacher-expert:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: teacher-1-expert
    overrides:
      model.init_args.teacher_scope: rollouts
    note: the teacher on the student's own rollouts alone
