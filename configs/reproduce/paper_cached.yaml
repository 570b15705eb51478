# The paper's Table I at the paper's budgets (N = 2000 buffer episodes, 1000 online episodes,
# 1000 test episodes, every method's epochs and batches of configs/experiment/*.yaml) in the
# fast path: every trained method reads the cached features of its views (RGB: the frozen
# detector's backbone, depth: a pooled depth grid; `activeview dataset features`) instead of
# training image encoders end to end, under bf16 autocast. Beyond the paper: its networks
# train their encoders; here only projections of the cached features are trained.
#
# Sized for 2 CPU cores and the default world (build it first, 13 min; the features are
# computed on first use, about 6 min, or ahead with `activeview dataset features`):
#   activeview dataset build --world configs/world/default.yaml --out data/default
#   activeview reproduce --preset paper_cached --out reports/paper_cached --categories kitchen
#   activeview reproduce --preset paper_cached --out reports/paper_cached   # the rest, later
# One category (12 methods x 3 seeds) is one sitting; the whole world is four, and each run
# finished in an earlier sitting is reused (README: "Paper-scale studies on 2 CPU cores").
# Table II's ablation is left out (48 more DT fits); the paper preset has it.
dataset: data/default
experiment: reproduce-paper-cached
tracking_root: mlruns
workers: 2
methods: [random, expert, reinforce, dqn, sac, cql-dqn-offline, cql-sac-offline, dt-offline,
          cql-dqn-online, cql-sac-online, dt-online-random, dt-online-expert, oracle]
categories: [bathroom, bedroom, kitchen, living_room]
seeds: [0, 1, 2]
evaluation: {split: test, episodes: 1000, seed: 0}
# DT-Offline, CQL-SAC-Offline and CQL-DQN-Offline are the first 15 epochs of DT-Online-Expert,
# CQL-SAC-Online and CQL-DQN-Online (same configs outside the online stage, same seeds): their
# rows are read from those fits' offline stages, evaluated at the stage's best-validation
# checkpoint as their own fits would be, instead of 9 fits of their own (README).
offline_from_online: true
# A sitting starts its longest fits first (seconds per fit in the 69 min 47 s bathroom sitting:
# DT-Online-Random 554-663, DT-Online-Expert 599-632, CQL-SAC-Online 459-461, SAC 403-421,
# CQL-DQN-Online 265-275, DQN 243-246), then the rest by gradient updates. By updates alone
# the DTs (5750 against SAC's 10,100) started last and the sitting ended on one running alone.
start_first: [dt-online-random, dt-online-expert, cql-sac-online, sac, cql-dqn-online, dqn]
bootstrap: {reps: 2000, seed: 0}
overrides:
  all:
    model.init_args.observation.rgb.backbone: "cached:detector"
    model.init_args.observation.depth.backbone: "cached:depth-grid"
    trainer.precision: bf16-mixed
    # Validation (200 episodes of the val plans, the best checkpoint's criterion, and the
    # diagnostics) every 5th epoch instead of every epoch: it took a third of a cached epoch.
    trainer.check_val_every_n_epoch: 5
    trainer.enable_progress_bar: false
    trainer.enable_model_summary: false
  # The SAC family's actor and critics share one observation encoder, trained by the critics
  # (SAC-AE, DrQ; the paper states no SAC architecture): 1.37 GFLOP per update instead of 2.22.
  # On the bathroom it moved one row: SAC under the paper's protocol, 1.26x against 1.51x (README).
  sac: {model.init_args.shared_encoder: true}
  cql-sac-offline: {model.init_args.shared_encoder: true}
  cql-sac-online: {model.init_args.shared_encoder: true}
  # The DTs keep dropout 0.1 on embeddings and residual branches but not on the attention
  # weights (the paper states no dropout), so that attention takes the fused kernels. They
  # compute their last block at the observation tokens alone, the only ones read (the same
  # function, 3.13 GFLOP per update instead of 3.76), and their rollouts keep each token's
  # keys and values instead of recomputing the context at every step (the same actions).
  dt-offline: &dt
    model.init_args.dt.attention_dropout: 0.0
    model.init_args.dt.prune_last_block: true
    model.init_args.dt.kv_cache: true
  dt-online-random: *dt
  dt-online-expert: *dt
