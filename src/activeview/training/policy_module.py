"""What every learned method's LightningModule shares: its interface to fit, and validation.

``activeview fit``, the online callback and evaluation only use this interface: the horizon T,
the context K, the observation keys and name, the depth range, the batch kind the data module
must produce, ``policy(temperature)`` and ``hparams.method`` / ``hparams.seed``. Validation
rolls the greedy policy out on the validation episodes and logs the evaluation metrics, per
category and overall, with the diagnostics of :mod:`activeview.training.diagnostics` (the greedy
policy is also rolled out on a fixed draw of training-plan episodes); each training epoch logs
its sampler's effective sample size. Checkpoints carry the run record and the online flag.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import lightning as L
import numpy as np
import torch
from torch import Tensor, nn

from activeview.data.bank import SceneBank
from activeview.envs.batched import BatchedEnv
from activeview.envs.episodes import DEFAULT_HELDOUT_FRACTION
from activeview.evaluation.evaluate import evaluate_policy
from activeview.evaluation.report import EvaluationReport, summarize
from activeview.evaluation.rollout import Rollout, rollout, rollout_batches
from activeview.models.encoders import ObservationConfig
from activeview.policies.base import Policy
from activeview.training.checkpoints import write_meta
from activeview.training.diagnostics import (
    ValidationReference,
    coverage_metrics,
    sampler_metrics,
)
from activeview.utils.errors import UserError


class TrainingDivergedError(UserError):
    """The loss became NaN or infinite."""


class PolicyModule(L.LightningModule):
    """Base of the methods' modules. Subclasses set ``observation_config`` and ``hparams``
    (with ``method`` and ``seed``) and implement ``horizon``, ``context`` and ``policy``."""

    batch_kind = "windows"  # see TrajectoryDataModule.batch_kind
    conditions_on_return = False  # True: policy() takes a target_return (online.target_return)
    needs_teacher = False  # True: its labels use data.teacher's action values
    observation_config: ObservationConfig

    def __init__(self) -> None:
        super().__init__()
        self.online = False  # switched on by the online fine-tuning callback
        self._val_rollouts: list[Rollout] = []
        self._reference: ValidationReference | None = None

    def stage_value(self, offline: float, online: float | None) -> float:
        """A setting with an online-stage override: ``online`` once that stage has begun
        (unless null), ``offline`` before."""
        return online if self.online and online is not None else offline

    @property
    def horizon(self) -> int:
        raise NotImplementedError

    @property
    def context(self) -> int:
        raise NotImplementedError

    @property
    def observation_keys(self) -> list[str]:
        return list(self.observation_config.keys)

    @property
    def observation_name(self) -> str:
        return self.observation_config.name

    @property
    def max_depth(self) -> float:
        return self.observation_config.max_depth

    @property
    def images(self) -> bool:
        """Whether the policy reads views (else the env can skip gathering them)."""
        return bool({"rgb", "depth"} & set(self.observation_keys))

    @property
    def view_sizes(self) -> dict[str, int]:
        """The size each view read as pixels is resized to (a fused RGB-D encoder's for both)."""
        config = self.observation_config
        sizes = {}
        for modality in ("rgb", "depth"):
            part = config.rgb if config.fused else getattr(config, modality)
            if part is not None and part.cached is None and modality in self.observation_keys:
                sizes[modality] = part.image_size
        return sizes

    def policy(self, temperature: float = 0.0) -> Policy:
        """The batched policy: greedy at ``temperature`` 0, exploring above."""
        raise NotImplementedError

    def exported_network(self) -> tuple[nn.Module, tuple[str, ...]] | None:
        """The network to log as an MLflow model and the batch keys its forward reads
        (None: this method has none to export)."""
        return None

    def log_step_metrics(self, metrics: Mapping[str, Tensor], batch_size: int) -> None:
        """Logs a training step's metrics, skipping the steps whose values no one reads.

        Lightning writes step metrics to the loggers every ``trainer.log_every_n_steps`` steps
        only, yet each ``self.log`` costs about a millisecond: a tenth of a cached-feature SAC
        step. Without a progress bar to show them, the other steps' values are dropped unread,
        so they are not logged at all; the MLflow record is the same.
        """
        trainer = self._trainer
        # Lightning's own test of a writing step (private; the pinned Lightning 2.6 has it).
        if (
            trainer is not None
            and trainer.progress_bar_callback is None
            and not trainer._logger_connector.should_update_logs
        ):
            return
        self.log_dict(metrics, prog_bar=True, batch_size=batch_size)

    def on_train_batch_start(self, batch: Any, batch_index: int) -> None:
        # Dropout and sampling of each step depend on the step only: a resumed run repeats
        # them, though Lightning draws from the global RNG at other points when it resumes.
        sequence = np.random.SeedSequence([self.hparams.seed, self.global_rank, self.global_step])
        seed = int(sequence.generate_state(1)[0])
        if self.device.type == "cpu":
            # The CPU's generator is the only one a CPU step draws from; torch.manual_seed
            # seeds every backend too, at about a millisecond per step.
            torch.default_generator.manual_seed(seed)
        else:
            torch.manual_seed(seed)

    def on_train_epoch_start(self) -> None:
        datamodule = self.trainer.datamodule
        trajectories = datamodule.buffer.trajectories
        weights = datamodule.window_spec.weights(trajectories, datamodule.bank.pose_plan)
        online = datamodule.buffer.collected_online()
        self.log_dict(sampler_metrics(trajectories, weights, online))
        self.log_dict(coverage_metrics(trajectories, datamodule.bank))

    def on_validation_epoch_start(self) -> None:
        self._val_rollouts = []

    def validation_step(self, episode_ids: torch.Tensor, batch_index: int) -> None:
        env = BatchedEnv(
            self.trainer.datamodule.bank,
            horizon=self.horizon,
            max_depth=self.max_depth,
            images=self.images,
        )
        seed = np.random.SeedSequence([self.hparams.seed, batch_index])
        self._val_rollouts.append(rollout(self.policy(), env, episode_ids.cpu().numpy(), seed))

    def on_validation_epoch_end(self) -> None:
        if not self._val_rollouts:
            return
        records = gather_rollouts(self, self._val_rollouts)
        report = summarize(self.trainer.datamodule.bank, records, self.hparams.method, "val")
        metrics = report.metrics("val")
        if not self.trainer.sanity_checking:  # its metrics are discarded
            metrics |= self.diagnose(records)
        self.log_dict(metrics, sync_dist=False, rank_zero_only=False)
        self._val_rollouts = []

    def diagnose(self, val: Rollout) -> dict[str, float]:
        """:meth:`ValidationReference.metrics` of the gathered ``val`` rollouts and of the greedy
        policy on the reference's training-plan episodes (every rank plays all of them)."""
        datamodule = self.trainer.datamodule
        if self._reference is None:
            self._reference = ValidationReference.build(
                datamodule.bank,
                datamodule.val_episode_ids,
                datamodule.train_episode_ids,
                self.horizon,
                datamodule.seed,
            )
        env = BatchedEnv(
            datamodule.bank, horizon=self.horizon, max_depth=self.max_depth, images=self.images
        )
        train_plans = rollout_batches(
            self.policy(),
            env,
            self._reference.train_ids,
            self.hparams.seed,
            datamodule.val_batch_size,
        )
        return self._reference.metrics(val, train_plans)

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint["online"] = self.online
        write_meta(checkpoint, self)

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        self.online = bool(checkpoint.get("online", False))


def evaluate_module(
    module: PolicyModule,
    bank: SceneBank,
    name: str,
    split: str,
    episodes: int,
    seed: int,
    horizon: int | None = None,
    heldout_fraction: float = DEFAULT_HELDOUT_FRACTION,
) -> EvaluationReport:
    """:func:`evaluate_policy`'s report of the module's greedy policy, fed the views it reads,
    clipped as in training, over ``horizon`` steps (default: the module's), with the training
    starts split by ``heldout_fraction`` (the module's data.heldout_fraction)."""
    with torch.no_grad():
        return evaluate_policy(
            bank,
            module.policy(),
            name,
            split,
            episodes,
            seed,
            module.horizon if horizon is None else horizon,
            module.images,
            module.max_depth,
            heldout_fraction,
        )


def gather_rollouts(module: L.LightningModule, rollouts: list[Rollout]) -> Rollout:
    """This rank's rollouts joined, then every rank's (in rank order) under DDP."""
    local = Rollout.concat(rollouts)
    if module.trainer.world_size == 1:
        return local
    # Gloo has no int16 (the detection counts): integers travel as int64, then cast back.
    gathered = {
        name: module.all_gather(torch.from_numpy(value.astype(_wire_dtype(value.dtype))))
        for name, value in local.__dict__.items()
    }
    return Rollout(
        **{
            name: value.flatten(0, 1).cpu().numpy().astype(getattr(local, name).dtype)
            for name, value in gathered.items()
        }
    )


def _wire_dtype(dtype: np.dtype) -> np.dtype:
    return np.dtype(np.int64) if dtype.kind in "biu" else dtype
