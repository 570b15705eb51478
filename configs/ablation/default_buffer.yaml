# configs/ablation/quickstart_buffer.yaml's teacher weights on the default world (20 training
# plans per category), 1, 0.5, 0.25 and 0.1: where part of every label is the behaviour's action,
# does the Expert's buffer keep a head start that the teacher's online labels do not erase?
# (issue: the paper's effect, its ordering DT-Online-Expert > DT-Offline > DT-Online-Random.)
# The quickstart's budget (500 buffer trajectories, 1500 online episodes), all four categories
# in one model, 3 seeds, the same 1000 episodes per protocol; ordering.md gives the ordering's
# steps. Two more pairs keep the behaviour's labels where the teacher leaves them: the teacher in
# the online stage alone (online_teacher_weight; DT-Offline is then behaviour cloning), and the
# teacher on the student's own rollouts alone (teacher_scope: rollouts, DAgger's aggregation).
#   activeview dataset build --world configs/world/default.yaml --out data/default --workers 2
#   activeview ablation --config configs/ablation/default_buffer.yaml --out reports/default_buffer
dataset: data/default
experiment: default-buffer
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
  teacher-0.25-expert:
    config: configs/experiment/quickstart_teacher.yaml
    overrides:
      model.init_args.teacher_weight: 0.25
    note: a quarter of every label the teacher's, after the Expert's buffer
  teacher-0.25-random:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: teacher-0.25-expert
    overrides:
      model.init_args.teacher_weight: 0.25
      model.init_args.method: dt-online-random
      data.behaviour: random
    note: the same quarter-teacher recipe after a Random policy's buffer
  teacher-0.1-expert:
    config: configs/experiment/quickstart_teacher.yaml
    overrides:
      model.init_args.teacher_weight: 0.1
    note: a tenth of every label the teacher's, after the Expert's buffer
  teacher-0.1-random:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: teacher-0.1-expert
    overrides:
      model.init_args.teacher_weight: 0.1
      model.init_args.method: dt-online-random
      data.behaviour: random
    note: the same tenth-teacher recipe after a Random policy's buffer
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
  rollouts-teacher-1000-expert:
    config: configs/experiment/quickstart_teacher.yaml
    overrides:
      model.init_args.teacher_scope: rollouts
      data.buffer_size: 1000
    note: the teacher on the student's rollouts alone, with 1000 buffer trajectories (the last of the Expert's leave after 1000 of the 1500 online episodes)
  rollouts-teacher-1000-random:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: rollouts-teacher-1000-expert
    overrides:
      model.init_args.teacher_scope: rollouts
      model.init_args.method: dt-online-random
      data.behaviour: random
      data.buffer_size: 1000
    note: the same after 1000 Random-policy trajectories
  rollouts-teacher-2000-expert:
    config: configs/experiment/quickstart_teacher.yaml
    overrides:
      model.init_args.teacher_scope: rollouts
      data.buffer_size: 2000
    note: the teacher on the student's rollouts alone, with 2000 buffer trajectories (500 of the Expert's are left at the end of the 1500 online episodes)
  rollouts-teacher-2000-random:
    config: configs/experiment/quickstart_teacher.yaml
    baseline: rollouts-teacher-2000-expert
    overrides:
      model.init_args.teacher_scope: rollouts
      model.init_args.method: dt-online-random
      data.behaviour: random
      data.buffer_size: 2000
    note: the same after 2000 Random-policy trajectories
