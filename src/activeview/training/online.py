"""Stage 2 of Algorithm 1: roll the current policy out between epochs and refill the FIFO buffer.

After every epoch from ``start_epoch - 1`` on, the callback plays ``episodes_per_rollout``
training episodes with actions sampled from the DT (at ``temperature``), adds them to the
buffer with their true returns-to-go (hindsight return relabelling) and switches the module to
its online loss. It stops the run after the epoch that trained on the last of ``max_episodes``.

Before the first rollout it saves the offline stage's model as ``offline.ckpt`` beside the run's
other checkpoints: that model is DT-Offline (or the pre-trained start of any online method).
As the first online epoch starts, it copies the run's best checkpoint so far to
``offline_best.ckpt``: the offline stage's best-validation model, the checkpoint an offline fit
of the same config and seed would evaluate (its epochs are this run's first ones, update for
update), or the model that left the stage where no validation ran in it.

Under DDP rank 0 rolls out and broadcasts the trajectories, so every rank's buffer stays equal.
Episode choice and action sampling are seeded by (seed, epoch): a resumed run repeats them.
"""

from __future__ import annotations

import math
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
from lightning.pytorch.callbacks import Callback

from activeview.envs.batched import BatchedEnv
from activeview.evaluation.report import summarize
from activeview.evaluation.rollout import Rollout, rollout
from activeview.policies.base import Policy
from activeview.training.buffer import Trajectories
from activeview.utils.errors import ConfigError

OFFLINE_CHECKPOINT = "offline.ckpt"
OFFLINE_BEST_CHECKPOINT = "offline_best.ckpt"


@dataclass(frozen=True)
class OnlineConfig:
    """The online stage (the ``online:`` block of an experiment; null = offline only).

    Args:
        start_epoch: the first online epoch; epochs before it are the offline stage.
        episodes_per_rollout: episodes added to the buffer before each online epoch.
        max_episodes: the online stage's interaction budget in episodes.
        temperature: softmax temperature of the sampled exploration actions.
        target_return: the first return-to-go of the rollouts (null = the module's, the one
            it is evaluated with). The online DT explores with one above it (twice, in its
            gym runs) to ask for better trajectories than it has seen. Return-conditioned
            modules only (the DT): refused for the Markov baselines.
    """

    start_epoch: int = 10
    episodes_per_rollout: int = 10
    max_episodes: int = 500
    temperature: float = 1.0
    target_return: float | None = None

    def __post_init__(self) -> None:
        if self.start_epoch < 1:
            raise ValueError(
                f"online.start_epoch must be >= 1 (epoch 0 trains on the offline buffer), "
                f"got {self.start_epoch}"
            )
        if self.episodes_per_rollout < 1 or self.max_episodes < 1:
            raise ValueError("online.episodes_per_rollout and online.max_episodes must be >= 1")
        if self.temperature <= 0:
            raise ValueError(f"online.temperature must be positive, got {self.temperature}")

    @property
    def epochs(self) -> int:
        """Training epochs of the whole run: offline ones, then one per rollout."""
        return self.start_epoch + math.ceil(self.max_episodes / self.episodes_per_rollout)

    def check_module(self, module: L.LightningModule) -> None:
        if self.target_return is not None and not module.conditions_on_return:
            raise ConfigError(
                f"online.target_return={self.target_return} sets a return-to-go, but "
                f"{type(module).__name__} does not condition on one: set online.target_return "
                "null"
            )

    def check_max_epochs(self, max_epochs: int | None) -> None:
        if max_epochs is not None and 0 <= max_epochs < self.epochs:
            raise ConfigError(
                f"trainer.max_epochs={max_epochs} ends before the online stage does: "
                f"{self.start_epoch} offline epochs + one epoch per rollout need "
                f"trainer.max_epochs >= {self.epochs} (or -1)"
            )


class OnlineFinetuning(Callback):
    """Runs the :class:`OnlineConfig` stage; ``seed`` seeds episode choice and sampling."""

    def __init__(self, config: OnlineConfig, seed: int = 0) -> None:
        self.config = config
        self.seed = seed
        self.episodes_done = 0
        self.rollout_seconds = 0.0

    def setup(self, trainer: L.Trainer, pl_module: L.LightningModule, stage: str) -> None:
        self.config.check_module(pl_module)
        if not trainer.fast_dev_run:  # its single epoch is checked in on_train_epoch_end
            self.config.check_max_epochs(trainer.max_epochs)

    def on_train_epoch_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        # Not at the offline stage's last epoch end: the best checkpoint is saved after this
        # callback's hooks there (Lightning runs ModelCheckpoint last).
        if trainer.current_epoch == self.config.start_epoch:
            save_offline_best_checkpoint(trainer)

    def on_train_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.sanity_checking:
            return
        # A fast_dev_run's one epoch is followed by a rollout, so the online code runs too.
        if trainer.current_epoch + 1 < self.config.start_epoch and not trainer.fast_dev_run:
            return
        if self.episodes_done >= self.config.max_episodes:
            trainer.should_stop = True
            return
        if self.episodes_done == 0:
            save_offline_checkpoint(trainer)
        started = time.perf_counter()
        records = self._collect(trainer, pl_module) if trainer.is_global_zero else None
        records = trainer.strategy.broadcast(records, src=0)
        trainer.datamodule.add_trajectories(
            Trajectories.from_rollout(records, trainer.datamodule.bank)
        )
        self.episodes_done += len(records.episode)
        pl_module.online = True
        self.rollout_seconds += time.perf_counter() - started
        report = summarize(trainer.datamodule.bank, records, pl_module.hparams.method, "train")
        pl_module.log_dict(
            report.metrics("online", per_category=False)
            | {"online/episodes": float(self.episodes_done)}
        )

    def _collect(self, trainer: L.Trainer, pl_module: L.LightningModule) -> Rollout:
        datamodule = trainer.datamodule
        n = min(self.config.episodes_per_rollout, self.config.max_episodes - self.episodes_done)
        choose, act = np.random.SeedSequence([self.seed, trainer.current_epoch]).spawn(2)
        ids = np.random.default_rng(choose).choice(datamodule.train_episode_ids, size=n)
        model = pl_module.model
        env = BatchedEnv(
            datamodule.bank,
            horizon=pl_module.horizon,
            max_depth=pl_module.max_depth,
            images=pl_module.images,
        )
        was_training = model.training
        model.eval()
        try:
            records = rollout(self._exploration_policy(pl_module), env, ids, act)
        finally:
            model.train(was_training)
        return records

    def _exploration_policy(self, pl_module: L.LightningModule) -> Policy:
        if self.config.target_return is None:
            return pl_module.policy(self.config.temperature)
        return pl_module.policy(self.config.temperature, target_return=self.config.target_return)

    def state_dict(self) -> dict[str, Any]:
        return {"episodes_done": self.episodes_done}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.episodes_done = int(state_dict["episodes_done"])


def save_offline_checkpoint(trainer: L.Trainer) -> None:
    """Save the model as it leaves the offline stage, where the run keeps its checkpoints.

    Every rank calls it (saving synchronises them); nothing is saved without a checkpoint
    directory, as in a ``fast_dev_run``.
    """
    callback = trainer.checkpoint_callback
    if not trainer.fast_dev_run and callback is not None and callback.dirpath is not None:
        trainer.save_checkpoint(Path(callback.dirpath) / OFFLINE_CHECKPOINT)


def save_offline_best_checkpoint(trainer: L.Trainer) -> None:
    """Copy the best checkpoint so far (else ``offline.ckpt``) to ``offline_best.ckpt`` on rank
    0; nothing without a checkpoint directory."""
    callback = trainer.checkpoint_callback
    if trainer.fast_dev_run or callback is None or callback.dirpath is None:
        return
    if trainer.is_global_zero:
        directory = Path(callback.dirpath)
        best = Path(callback.best_model_path) if callback.best_model_path else None
        source = best if best is not None and best.is_file() else directory / OFFLINE_CHECKPOINT
        if source.is_file():
            shutil.copyfile(source, directory / OFFLINE_BEST_CHECKPOINT)
    trainer.strategy.barrier()
