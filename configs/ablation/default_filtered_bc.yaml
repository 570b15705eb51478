# Filtered behaviour cloning (%BC) against the paper's sampler on the default world, without
# the teacher (issue: the paper's effect; its leads name %BC as a baseline row). Every row is
# quickstart_cached.yaml (cached features, N = 500 Expert trajectories, 1050 updates, 1500
# online episodes) on the default world's 20 training plans per category, all four categories
# in one model, 3 seeds, the same 1000 episodes per protocol:
#   activeview ablation --config configs/ablation/default_filtered_bc.yaml --out reports/default_filtered_bc
# `data.sampler: top` draws windows uniformly from the best `data.top_fraction` of the buffer's
# returns (ties with the last kept), offline and online alike: online it imitates the best of
# its own rollouts (the FIFO buffer's top share), with no return to steer by beyond the DT's.
# `data.top_within: plan` filters within each floor plan instead (the control for plan coverage).
dataset: data/default
experiment: default-filtered-bc
workers: 2
seeds: [0, 1, 2]
levers:
  filtered-bc-10:
    config: configs/experiment/quickstart_cached.yaml
    overrides: {data.sampler: top, data.top_fraction: 0.1}
    note: uniform over the best 10 % of the buffer's returns (%BC), offline and online
  variance-sampler:
    config: configs/experiment/quickstart_cached.yaml
    overrides: {data.sampler: variance}
    note: the paper's sampler (reward variance, 5 % floor) at the same budget
  return-sampler:
    config: configs/experiment/quickstart_cached.yaml
    note: quickstart_cached.yaml as it is, exp(return / 0.5)
  filtered-bc-25:
    config: configs/experiment/quickstart_cached.yaml
    overrides: {data.sampler: top, data.top_fraction: 0.25}
    note: uniform over the best 25 % of the buffer's returns
  filtered-bc-10-per-plan:
    config: configs/experiment/quickstart_cached.yaml
    overrides: {data.sampler: top, data.top_fraction: 0.1, data.top_within: plan}
    note: the best 10 % of each floor plan's trajectories, so that every training plan stays
  filtered-bc-25-per-plan:
    config: configs/experiment/quickstart_cached.yaml
    overrides: {data.sampler: top, data.top_fraction: 0.25, data.top_within: plan}
    note: the best 25 % of each floor plan's trajectories
