# The lever ablation on the quickstart world (issue: the paper's effect). Every row trains on all
# four categories of data/quickstart on cached features (so a fit takes minutes on 2 cores),
# 3 seeds each, and is evaluated on the same 1000 test episodes (unseen floor plans); the table
# gives each row's reward as a multiple of the Expert's on those episodes. Regenerate with
#   activeview ablation --config configs/ablation/quickstart.yaml --out reports/ablation
# (features first: `activeview dataset features --dataset data/quickstart --encoder detector`
# and `--encoder depth-grid`, or let the first fit compute them).
dataset: data/quickstart
experiment: ablation-quickstart
workers: 2
seeds: [0, 1, 2]
levers:
  return-sampler:
    config: configs/experiment/quickstart_cached.yaml
    note: the quickstart recipe on cached features; draws trajectories by exp(return / 0.5)
  variance-sampler:
    config: configs/experiment/quickstart_cached.yaml
    overrides: {data.sampler: variance}
    note: the quickstart budget with the paper's trajectory sampler instead
  oracle-teacher:
    config: configs/experiment/quickstart_teacher.yaml
    note: labels softmax(Q*/0.1) of the Oracle on every buffer state, the student's rollouts included
  behaviour-mixture:
    config: configs/experiment/quickstart_cached.yaml
    overrides:
      data.behaviour: {oracle: 0.5, expert: 0.5}
      data.behaviour_noise: 0.5
      data.sampler: uniform
    note: oracle + expert buffer, epsilon up to 0.5; a buffer whose returns spread from similar starts, for return conditioning
