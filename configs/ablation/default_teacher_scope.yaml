# Where the teacher labels, against the recipe that labels every window (issue: the paper's
# effect): the Expert-buffer rows of configs/ablation/default_buffer.yaml, each paired with
# quickstart_teacher.yaml on the same episodes. The same experiment, so its finished fits are
# reused (run default_buffer.yaml first, or this trains them), and the recipe with 1000 buffer
# trajectories separates that buffer from the lever.
#   activeview ablation --config configs/ablation/default_teacher_scope.yaml --out reports/default_teacher_scope
dataset: data/default
experiment: default-buffer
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
  teacher-1-1000-expert:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: teacher-1-expert
    overrides:
      data.buffer_size: 1000
    note: quickstart_teacher.yaml with 1000 buffer trajectories, the teacher on every window
  rollouts-teacher-1000-expert:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: teacher-1-1000-expert
    overrides:
      model.init_args.teacher_scope: rollouts
      data.buffer_size: 1000
    note: the same with 1000 buffer trajectories
