# The paper's experiments: every method of Table I x 4 categories x 3 seeds, plus Table II's
# ablation of DT-Online-Expert, at the budgets of configs/experiment/*.yaml (the paper's:
# N = 2000 buffer episodes, 1000 online episodes, 1000 test episodes).
#
# SIZED FOR A GPU MACHINE and the default world (build it first, 13 min on 2 cores):
#   activeview dataset build --world configs/world/default.yaml --out data/default
#   activeview reproduce --preset paper --out reports/paper
# 120 Table I fits + 36 ablation fits. Each experiment config is sized for about an hour on
# 2 CPU cores, so on CPU this is days; not measured on a GPU here. Raise `workers` to run
# several fits side by side on one GPU (each gets cores // workers CPU threads for its data);
# on several GPUs the workers take them round-robin. On a SLURM cluster, one job per fit:
#   activeview reproduce --preset paper --out reports/paper --launcher submitit \
#       --slurm-partition <partition> --slurm-gpus-per-task 1   (needs MLFLOW_TRACKING_URI: README)
# Interrupted? Run the same command again: finished runs are skipped.
dataset: data/default
experiment: reproduce-paper
tracking_root: mlruns
workers: 4
methods: [random, expert, reinforce, dqn, sac, cql-dqn-offline, cql-sac-offline, dt-offline,
          cql-dqn-online, cql-sac-online, dt-online-random, dt-online-expert, oracle]
categories: [bathroom, bedroom, kitchen, living_room]
seeds: [0, 1, 2]
ablation:
  method: dt-online-expert
  variants: [rgb+depth, without-rgb, without-depth, without-both]
evaluation: {split: test, episodes: 1000, seed: 0}
bootstrap: {reps: 2000, seed: 0}
