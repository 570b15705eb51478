# Why is the best recipe's offline stage so weak on the Expert's buffer? (issue: the paper's effect.)
# Trained offline on the teacher's labels, the same 750 updates reach 0.59x the Expert from the
# Expert's 2000 trajectories and 1.22x from a Random policy's (configs/ablation/default_60_rtg.yaml's
# ablation_test_offline.md), although the Random buffer acts from only a quarter more distinct
# states. One reading: each window's context holds the behaviour's own actions, which the labels
# (the Oracle's) do not follow and the student's rollouts never reproduce; a Random context
# carries nothing a student could come to rely on. These rows take the actions out of the context
# (model.dt.action_tokens: false) on both buffers, offline only (the offline stage of
# default_60_teacher_rtg.yaml: 15 epochs of 50 updates), the same 1000 test episodes as the other
# default_60 ablations. The other reading is where the labelled states lie: the buffers'
# data/start_distance, and a last row whose Expert takes random actions (data.behaviour_noise), so
# that its states spread off the Expert's paths (as DART's noise does for imitation), and the
# Oracle's own paths (many states, far from the starts).
# Measured (3 seeds, test plans, best validation checkpoint; README): the Expert's buffer 0.84x with
# the actions and 0.85x without; the noisy Expert's 0.96x; the Oracle's 0.83x; the Random policy's
# 1.22x with, 1.14x without. Not the actions: the buffers rank by how near their states lie to the
# starts (data/start_distance), not by how many there are.
#   activeview ablation --config configs/ablation/default_60_offline_context.yaml --out reports/default_60_offline_context
dataset: data/default_60
experiment: default-60-offline-context
workers: 2
seeds: [0, 1, 2]
levers:
  expert-buffer:
    config: configs/experiment/default_60_teacher_rtg.yaml
    overrides:
      model.init_args.method: dt-offline
      online: null
      trainer.max_epochs: 15
    note: the best recipe's offline stage (DT-Offline with the return-following teacher's labels on the Expert's states)
  expert-buffer-no-actions:
    config: configs/experiment/default_60_teacher_rtg.yaml
    baseline: expert-buffer
    overrides:
      model.init_args.method: dt-offline
      model.init_args.dt.action_tokens: false
      online: null
      trainer.max_epochs: 15
    note: the same without the context's actions
  random-buffer:
    config: configs/experiment/default_60_teacher_rtg.yaml
    baseline: expert-buffer
    overrides:
      model.init_args.method: dt-offline
      data.behaviour: random
      online: null
      trainer.max_epochs: 15
    note: the offline stage of DT-Online-Random with the teacher (2000 Random-policy trajectories)
  random-buffer-no-actions:
    config: configs/experiment/default_60_teacher_rtg.yaml
    baseline: random-buffer
    overrides:
      model.init_args.method: dt-offline
      model.init_args.dt.action_tokens: false
      data.behaviour: random
      online: null
      trainer.max_epochs: 15
    note: the same without the context's actions
  noisy-expert-buffer:
    config: configs/experiment/default_60_teacher_rtg.yaml
    baseline: expert-buffer
    overrides:
      model.init_args.method: dt-offline
      data.behaviour_noise: 0.5
      online: null
      trainer.max_epochs: 15
    note: the Expert with random actions (each episode's epsilon uniform in [0, 0.5]), so its states spread off the Expert's paths while its direction stays
  oracle-buffer:
    config: configs/experiment/default_60_teacher_rtg.yaml
    baseline: expert-buffer
    overrides:
      model.init_args.method: dt-offline
      data.behaviour: oracle
      online: null
      trainer.max_epochs: 15
    note: the Oracle's own trajectories, the paths a student of its labels would take (far from the starts, narrow)
