# The paper's ordering DT-Online-Expert > DT-Offline > DT-Online-Random (README: "ordering") at
# the paper's budgets in the fast path: paper_cached.yaml's three DT methods and the reference
# policies only, with its settings and overrides key for key, so that its runs are the same runs
# (the same MLflow experiment, the same run configs): a category here takes 6 DT fits, about
# 30 minutes on 2 CPU cores instead of a full sitting's 70, and a later paper_cached sitting of
# that category reuses them (tests/study/test_presets.py checks that the two files agree).
#   activeview reproduce --preset configs/reproduce/paper_cached_ordering.yaml \
#     --out reports/paper_cached_ordering --categories bedroom
dataset: data/default
experiment: reproduce-paper-cached
tracking_root: mlruns
workers: 2
methods: [random, expert, dt-offline, dt-online-random, dt-online-expert, oracle]
categories: [bathroom, bedroom, kitchen, living_room]
seeds: [0, 1, 2]
evaluation: {split: test, episodes: 1000, seed: 0}
offline_from_online: true
start_first: [dt-online-random, dt-online-expert]
bootstrap: {reps: 2000, seed: 0}
overrides:
  all:
    model.init_args.observation.rgb.backbone: "cached:detector"
    model.init_args.observation.depth.backbone: "cached:depth-grid"
    trainer.precision: bf16-mixed
    trainer.check_val_every_n_epoch: 5
    trainer.enable_progress_bar: false
    trainer.enable_model_summary: false
  dt-offline: &dt
    model.init_args.dt.attention_dropout: 0.0
    model.init_args.dt.prune_last_block: true
    model.init_args.dt.kv_cache: true
  dt-online-random: *dt
  dt-online-expert: *dt
