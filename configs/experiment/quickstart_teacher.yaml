# Beyond the paper: the quickstart on cached features with the Oracle as a privileged teacher
# (Learning by Cheating, DAgger). Every window's labels are softmax(Q* / 0.1) of the Oracle's
# exact action values at its states: the Expert's states in the offline stage, the student's own
# sampled rollouts in the online stage, so the online stage corrects the states the student
# reaches itself. The labels no longer depend on which trajectory a window comes from, so windows
# are drawn uniformly (the return sampler's few favoured trajectories would only shrink the
# data). Everything else is quickstart_cached.yaml's: the two compare at the same budget.
seed_everything: 0
model:
  class_path: activeview.algorithms.dt.DecisionTransformerModule
  init_args:
    method: dt-online-expert
    entropy_weight: 0.1
    online_entropy_weight: 0.1
    teacher_weight: 1.0
    teacher_temperature: 0.1
    observation:
      rgb: {backbone: "cached:detector"}
      depth: {backbone: "cached:depth-grid"}
data:
  dataset: data/quickstart
  behaviour: expert
  teacher: oracle
  buffer_size: 500
  sampler: uniform
  batch_size: 32
  steps_per_epoch: 25
  val_episodes: 100
  val_batch_size: 100
online:
  start_epoch: 12
  episodes_per_rollout: 50
  max_episodes: 1500
  temperature: 1.0
trainer:
  gradient_clip_val: 1.0       # global gradient norm (the DT recipe)
  max_epochs: 42
evaluation:
  split: test
  episodes: 1000
tracking:
  experiment: quickstart-teacher
