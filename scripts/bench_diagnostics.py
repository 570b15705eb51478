"""What the run diagnostics (training/diagnostics.py) add to a fit of an experiment config.

    python scripts/bench_diagnostics.py --config configs/experiment/quickstart.yaml [--repeats 3]

Builds the experiment's model and data module as ``activeview fit`` does (no trainer, no MLflow
run) and times, in CPU seconds of this process (robust to other jobs on the machine; wall
seconds beside them), what a fit does per epoch: the training steps, the validation rollouts
and an online rollout; and what the diagnostics add: the references (once), the sampler's ESS
and the training-plan rollouts with their metrics (per validation), the RTG curve (at the end,
and every ``diagnostics.rtg_every_n_epochs`` epochs). The last line is the diagnostics' share
of the fit's estimated time, an upper bound: the fit's loading, evaluation and logging are left
out of the estimate.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import lightning as L
import numpy as np
import torch

from activeview.cli.fit import ActiveViewCLI
from activeview.envs import BatchedEnv
from activeview.evaluation.rollout import rollout, rollout_batches
from activeview.training.datamodule import TrajectoryDataModule
from activeview.training.diagnostics import ValidationReference, module_rtg_curve, sampler_metrics


class ModelAndDataCLI(ActiveViewCLI):
    """The experiment's model and data module only."""

    def instantiate_trainer(self, **kwargs):
        return None


def timed(work: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Median (CPU, wall) seconds of ``work()`` over ``repeats`` calls."""
    cpu, wall = [], []
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        work()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return float(np.median(cpu)), float(np.median(wall))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", required=True)
    parser.add_argument("--repeats", type=int, default=3)
    args, overrides = parser.parse_known_args()
    cli = ModelAndDataCLI(
        L.LightningModule,
        TrajectoryDataModule,
        subclass_mode_model=True,
        run=False,
        args=["--config", args.config, *overrides],
        save_config_callback=None,
    )
    model, data, config = cli.model, cli.datamodule, cli.config_init
    data.setup("fit")
    optimizer = model.configure_optimizers()["optimizer"]
    def train_epoch() -> None:
        model.train()
        for step, batch in enumerate(data.train_dataloader()):
            loss = model.training_step(batch, step)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()

    env = BatchedEnv(data.bank, model.horizon, model.max_depth, model.images)

    def val_rollouts(ids: np.ndarray) -> Callable[[], object]:
        return lambda: rollout_batches(model.policy(), env, ids, 0, data.val_batch_size)

    model.log_dict = lambda *args, **kwargs: None  # no trainer to log to
    references = []
    timings = {"training epoch": timed(train_epoch, args.repeats)}
    model.eval()
    with torch.no_grad():
        timings["validation rollouts"] = timed(val_rollouts(data.val_episode_ids), args.repeats)
        online = config.online
        if online is not None:
            ids = data.train_episode_ids[: online.episodes_per_rollout]
            timings["online rollout"] = timed(
                lambda: rollout(model.policy(online.temperature), env, ids, 0), args.repeats
            )
        timings["references (once)"] = timed(
            lambda: references.append(
                ValidationReference.build(
                    data.bank,
                    data.val_episode_ids,
                    data.train_episode_ids,
                    model.horizon,
                    data.seed,
                )
            ),
            args.repeats,
        )
        reference = references[-1]
        val = val_rollouts(data.val_episode_ids)()

        def per_validation() -> None:
            trajectories = data.buffer.trajectories
            weights = data.window_spec.weights(trajectories, data.bank.pose_plan)
            sampler_metrics(trajectories, weights, data.buffer.collected_online())
            reference.metrics(val, val_rollouts(reference.train_ids)())

        timings["diagnostics per validation"] = timed(per_validation, args.repeats)
        targets = config.diagnostics.rtg_targets
        rtg = (
            timed(lambda: module_rtg_curve(model, data, targets), args.repeats)
            if targets
            else (0, 0)
        )
        timings["RTG curve"] = rtg
    for name, (cpu, wall) in timings.items():
        print(f"{name:<28} {cpu:7.2f} s CPU {wall:7.2f} s wall")

    epochs = int(config.trainer.max_epochs or 1)
    rollouts = 0 if online is None else math.ceil(online.max_episodes / online.episodes_per_rollout)
    every = config.diagnostics.rtg_every_n_epochs
    curves = (1 + (epochs // every if every else 0)) if targets else 0
    for column, label in ((0, "CPU"), (1, "wall")):
        fit = epochs * (timings["training epoch"][column] + timings["validation rollouts"][column])
        fit += rollouts * timings.get("online rollout", (0.0, 0.0))[column]
        extra = timings["references (once)"][column] + curves * rtg[column]
        extra += epochs * timings["diagnostics per validation"][column]
        print(
            f"{label}: fit of {epochs} epochs and {rollouts} online rollouts ~{fit:.0f} s, "
            f"diagnostics +{extra:.1f} s = {extra / fit:.1%}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
