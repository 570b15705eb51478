"""What each row of an ablation's trajectory sampler draws from its offline buffer.

    python scripts/sampler_coverage.py --ablation configs/ablation/default_filtered_bc.yaml

For every lever and seed of the file, the data module is built as its fit builds it (the same
config and overrides; the buffer is read from ``data/buffers`` or collected again), but
without views or features, and its sampling weights over the offline buffer give: the
effective sample size, the mean return of a draw, the probability a draw is an episode of
return < 0.5, the training plans whose trajectories the offline stage's window draws reach at
least once in expectation, and each category's share of the draws.
"""

from __future__ import annotations

import argparse

import numpy as np

from activeview.cli.fit import build_cli
from activeview.study.ablation import load_ablation, plan_fits
from activeview.training.buffer import effective_sample_size
from activeview.training.datamodule import TrajectoryDataModule
from activeview.world.catalog import CATEGORIES


def offline_draws(cli) -> int:
    """Windows drawn before the online stage: its epochs x steps per epoch x batch."""
    data, online = cli.datamodule, cli.config_init.online
    epochs = cli.config_init.trainer.max_epochs if online is None else online.start_epoch
    return epochs * data.steps_per_epoch * data.batch_size


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ablation", required=True)
    parser.add_argument("--dataset", help="replaces the file's dataset")
    args = parser.parse_args()
    spec = load_ablation(args.ablation, dataset=args.dataset)
    for fit in plan_fits(spec):
        # fast_dev_run: a trainer without a logger, so no MLflow run is opened for nothing.
        cli = build_cli(["--config", str(fit.config), *fit.args, "--trainer.fast_dev_run", "true"])
        data = TrajectoryDataModule(
            **{**cli.config.data.as_dict(), "keys": ("target",), "view_sizes": None}
        )
        data.setup("fit")
        trajectories, bank = data.buffer.trajectories, data.bank
        weights = data.window_spec.weights(trajectories, bank.pose_plan)
        returns = trajectories.returns
        plan = bank.pose_plan[trajectories.pose[:, 0]]
        expected = np.bincount(plan, weights=weights * offline_draws(cli))
        category = bank.plan_category[plan]
        shares = " ".join(
            f"{name} {weights[category == index].sum():.2f}"
            for index, name in enumerate(CATEGORIES)
        )
        sampler = data.sampler
        if sampler == "top":
            sampler += f" {data.top_fraction} within {data.top_within}"
        print(
            f"{fit.method} seed {fit.seed} ({sampler}): ess {effective_sample_size(weights):.1f} "
            f"of {len(trajectories)}, drawn return {weights @ returns:.2f}, failed draws "
            f"{weights[returns < 0.5].sum():.3f}, plans with an expected offline draw "
            f"{int((expected >= 1).sum())} of {len(np.unique(plan))}, categories [{shares}]"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
