# Channels-last views (issue: training throughput). observation.channels_last stacks the views
# NHWC, in which the CPU's convolutions train faster at 64 px (the model's default encoders:
# 1.4-1.5x the step, scripts/bench_train.py --anchor d3rlpy); the same function, rounded
# differently. Does the layout change the policy? quickstart.yaml end to end (32 px encoders,
# NCHW, where that layout is faster) against the same recipe channels-last; 3 seeds, the same
# 1000 test episodes.
#   activeview dataset build --world configs/world/quickstart.yaml --out data/quickstart --workers 2
#   activeview ablation --config configs/ablation/quickstart_layout.yaml --out reports/quickstart_layout
dataset: data/quickstart
experiment: ablation-quickstart-layout
workers: 2
seeds: [0, 1, 2]
levers:
  nchw:
    config: configs/experiment/quickstart.yaml
    note: quickstart.yaml as it is, its views stacked NCHW
  channels-last:
    config: configs/experiment/quickstart.yaml
    baseline: nchw
    overrides:
      model.init_args.observation.channels_last: true
    note: the same recipe, its views stacked channels-last
