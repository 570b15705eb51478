# The end-to-end levers from DrQ and the online DT (issue: the paper's effect) on the quickstart
# world: quickstart.yaml (32 px encoders trained end to end, the return sampler) with random
# shift and colour jitter of the training views, or a learned entropy temperature (Zheng et al.
# 2022; quickstart_levers.yaml is the two together); and the fast encoders of the throughput
# benchmark (scripts/bench_train.py --variant fast-encoders: one RGB-D encoder with a stride-4
# stem): is its speed paid for in policy quality, and does it compose with the augmentation? 3
# seeds, the same 1000 test episodes.
# Regenerate with
#   activeview ablation --config configs/ablation/quickstart_levers.yaml --out reports/ablation_levers
dataset: data/quickstart
experiment: ablation-quickstart-levers
workers: 2
seeds: [0, 1, 2]
levers:
  end-to-end:
    config: configs/experiment/quickstart.yaml
    note: quickstart.yaml as it is
  augmentation:
    config: configs/experiment/quickstart.yaml
    overrides:
      model.init_args.augmentation: {shift: 2, color_jitter: 0.2}
    note: one 2 px random shift per window (views and boxes alike), brightness / contrast / saturation in [0.8, 1.2]
  learned-entropy:
    config: configs/experiment/quickstart.yaml
    overrides:
      model.init_args.target_entropy: 0.973
    note: lambda learnt towards an entropy of 0.5 log 7 nats, offline and online, from 0.1
  fast-encoders:
    config: configs/experiment/quickstart.yaml
    overrides:
      model.init_args.observation.fuse_rgbd: true
      model.init_args.observation.rgb.stem_stride: 4
    note: one encoder (rgb's widths) reads the RGB-D stack, its first block a 4x4 patch conv of stride 4 (scripts/bench_train.py's fast-encoders)
  fast-encoders-augmentation:
    config: configs/experiment/quickstart.yaml
    overrides:
      model.init_args.observation.fuse_rgbd: true
      model.init_args.observation.rgb.stem_stride: 4
      model.init_args.augmentation: {shift: 2, color_jitter: 0.2}
    note: the fast encoders with the augmentation row's shift and jitter (do the two compose?)
