# Does the Expert's buffer still matter once the Oracle teaches? (issue: the paper's effect, its
# ordering DT-Online-Expert > DT-Offline > DT-Online-Random.) With the teacher's labels alone
# (teacher_weight 1) the behaviour's actions are never a target, so a Random buffer can only
# differ from the Expert's by the states it holds; at teacher_weight 0.5 half of every label is
# the behaviour's action (the Expert's, the Random policy's, then the student's own in the online
# stage), and at 0 there is no teacher (the paper's labels, on the same uniform windows). One
# row per (teacher weight, buffer): quickstart_teacher.yaml after the Expert's 500 trajectories
# (DT-Online-Expert) and after a Random policy's (DT-Online-Random, compared with the Expert-buffer
# row of its weight on the same episodes). Each row's offline stage (DT-Offline of its buffer) is
# in ablation_test_offline.md. 3 seeds, the same 1000 episodes per protocol. Two more pairs keep
# the behaviour's labels where the teacher leaves them: the teacher in the online stage alone
# (online_teacher_weight), and on the student's own rollouts alone (teacher_scope: rollouts).
#   activeview dataset build --world configs/world/quickstart.yaml --out data/quickstart --workers 2
#   activeview ablation --config configs/ablation/quickstart_buffer.yaml --out reports/quickstart_buffer
dataset: data/quickstart
experiment: ablation-quickstart-buffer
workers: 2
seeds: [0, 1, 2]
levers:
  teacher-1-expert:
    config: configs/experiment/quickstart_teacher.yaml
    note: quickstart_teacher.yaml as it is (the teacher's labels alone), after the Expert's buffer
  teacher-1-random:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: teacher-1-expert
    overrides:
      model.init_args.method: dt-online-random
      data.behaviour: random
    note: the same recipe after a Random policy's buffer
  teacher-0.5-expert:
    config: configs/experiment/quickstart_teacher.yaml
    overrides:
      model.init_args.teacher_weight: 0.5
    note: half of every label the behaviour's action, half the teacher's, after the Expert's buffer
  teacher-0.5-random:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: teacher-0.5-expert
    overrides:
      model.init_args.teacher_weight: 0.5
      model.init_args.method: dt-online-random
      data.behaviour: random
    note: the same half-teacher recipe after a Random policy's buffer
  teacher-0-expert:
    config: configs/experiment/quickstart_teacher.yaml
    overrides:
      model.init_args.teacher_weight: 0.0
    note: no teacher (the paper's labels, uniform windows), after the Expert's buffer
  teacher-0-random:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: teacher-0-expert
    overrides:
      model.init_args.teacher_weight: 0.0
      model.init_args.method: dt-online-random
      data.behaviour: random
    note: no teacher after a Random policy's buffer
  online-teacher-expert:
    config: configs/experiment/quickstart_teacher.yaml
    overrides:
      model.init_args.teacher_weight: 0.0
      model.init_args.online_teacher_weight: 1.0
    note: the paper's labels offline (DT-Offline is behaviour cloning), the teacher's alone online (DAgger), after the Expert's buffer
  online-teacher-random:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: online-teacher-expert
    overrides:
      model.init_args.teacher_weight: 0.0
      model.init_args.online_teacher_weight: 1.0
      model.init_args.method: dt-online-random
      data.behaviour: random
    note: the same after a Random policy's buffer
  rollouts-teacher-expert:
    config: configs/experiment/quickstart_teacher.yaml
    overrides:
      model.init_args.teacher_scope: rollouts
    note: the teacher labels the student's own rollouts only; the buffer's Expert trajectories keep their actions as labels, offline and online (DAgger's aggregation)
  rollouts-teacher-random:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: rollouts-teacher-expert
    overrides:
      model.init_args.teacher_scope: rollouts
      model.init_args.method: dt-online-random
      data.behaviour: random
    note: the same after a Random policy's buffer, whose trajectories keep their random actions as labels
