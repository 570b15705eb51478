"""Diagnostics of a training run beyond its validation reward (logged to every run).

- The sampler: the effective sample size of the trajectory weights over the buffer each epoch
  draws from, and the share of draws going to failed trajectories (return < 0.5).
- The buffer's coverage each epoch: how much of its floor plans its trajectories walk through
  (distinct poses, distinct (target, pose) states), what a teacher can label, and how far from
  their starts.
- Validation (every policy module, see :class:`~activeview.training.policy_module.PolicyModule`):
  the x-Expert ratio on the validation plans and on a fixed draw of training-plan episodes (their
  difference is the generalisation gap), and agreement with the Oracle's actions and regret on
  the validation plans. The references (the Expert's returns, the Oracle's values) are computed
  once, in :class:`ValidationReference`.
- The RTG curve of a return-conditioned policy (the DT): its validation reward at each target
  return of ``diagnostics.rtg_targets``, at the end of training and every
  ``diagnostics.rtg_every_n_epochs`` epochs (:class:`RTGSensitivity`).
"""

from __future__ import annotations

from dataclasses import dataclass

import lightning as L
import numpy as np
import torch
from lightning.pytorch.callbacks import Callback

from activeview.data.bank import SceneBank
from activeview.envs.batched import BatchedEnv
from activeview.evaluation.diagnostics import (
    OracleValues,
    RTGCurve,
    check_rtg_targets,
    expert_returns,
    rtg_curve,
    x_expert,
)
from activeview.evaluation.evaluate import sample_episodes
from activeview.evaluation.metrics import FAILURE_RETURN
from activeview.evaluation.rollout import Rollout
from activeview.training.buffer import Trajectories, effective_sample_size
from activeview.training.datamodule import TrajectoryDataModule

# Seed stream of the training-plan episodes, apart from the val episodes' (the data seed alone).
TRAIN_PLANS_STREAM = 1


@dataclass(frozen=True)
class DiagnosticsConfig:
    """The RTG curve of a return-conditioned policy (the ``diagnostics:`` block).

    Args:
        rtg_targets: target returns (first returns-to-go) the greedy policy is rolled out with on
            the validation episodes, increasing; empty = no curve. The default spans 2 to the
            horizon T = 10.
        rtg_every_n_epochs: also log the curve's metrics every N epochs during training
            (0 = only at the end, which also logs its figure).
    """

    rtg_targets: tuple[float, ...] = (2.0, 4.0, 6.0, 8.0, 10.0)
    rtg_every_n_epochs: int = 0

    def __post_init__(self) -> None:
        check_rtg_targets(self.rtg_targets, "diagnostics.rtg_targets")
        if self.rtg_every_n_epochs < 0:
            raise ValueError(
                f"diagnostics.rtg_every_n_epochs must be >= 0 (0 = at the end only), got "
                f"{self.rtg_every_n_epochs}"
            )


DEFAULT_DIAGNOSTICS = DiagnosticsConfig()  # frozen: safe to share as a default argument


def sampler_metrics(
    trajectories: Trajectories, weights: np.ndarray, online: np.ndarray
) -> dict[str, float]:
    """``data/sampler_ess`` (of the draws' ``weights``), its fraction of the buffer size,
    ``data/failed_draw_share``: the probability a draw is a trajectory of return < 0.5, and
    ``data/rollout_draw_share``: that it is one of the ``online`` (the student's rollouts)."""
    ess = effective_sample_size(weights)
    failed = trajectories.returns < FAILURE_RETURN
    return {
        "data/sampler_ess": ess,
        "data/sampler_ess_fraction": ess / len(trajectories),
        "data/failed_draw_share": float(weights[failed].sum()),
        "data/rollout_draw_share": float(weights[online].sum()),
    }


def coverage_metrics(trajectories: Trajectories, bank: SceneBank) -> dict[str, float]:
    """How much of its floor plans the buffer walks through.

    ``data/pose_coverage``: distinct poses the trajectories visit (starts and every step's
    arrival) over all poses of the plans they start in; ``data/distinct_states``: distinct
    (target slot, pose) pairs acted from, the states a teacher labels; ``data/state_share``:
    their share of the buffer's N x T steps (1 = no state seen twice);
    ``data/start_distance``: the mean distance in metres of the poses acted from to their
    trajectory's start (where the labelled states lie: every episode begins at a start).
    """
    poses = np.unique(trajectories.pose)
    plans = np.unique(bank.pose_plan[trajectories.pose[:, 0]])
    plan_poses = (bank.pose_offset[plans + 1] - bank.pose_offset[plans]).sum()
    acted = trajectories.pose[:, :-1]
    states = np.unique(trajectories.slot[:, None] * bank.n_poses + acted)
    offset = bank.pose_xy[acted] - bank.pose_xy[trajectories.pose[:, :1]]
    return {
        "data/pose_coverage": float(len(poses) / plan_poses),
        "data/distinct_states": float(len(states)),
        "data/state_share": float(len(states) / acted.size),
        "data/start_distance": float(np.linalg.norm(offset, axis=-1).mean()),
    }


@dataclass(frozen=True)
class ValidationReference:
    """What validation compares a policy with, computed once per run.

    ``train_ids`` are training-plan episodes drawn once (as many as the val episodes, seeded);
    ``expert_return`` is the Expert's return per bank episode id (NaN outside the val and
    training-plan episodes); ``oracle`` holds the Oracle's values on the val episodes' targets.
    """

    val_ids: np.ndarray
    train_ids: np.ndarray
    expert_return: np.ndarray  # (len(bank.episodes),) float64
    oracle: OracleValues

    @classmethod
    def build(
        cls,
        bank: SceneBank,
        val_ids: np.ndarray,
        train_pool: np.ndarray,
        horizon: int,
        seed: int,
    ) -> ValidationReference:
        train_ids = sample_episodes(
            train_pool, len(val_ids), np.random.SeedSequence([seed, TRAIN_PLANS_STREAM])
        )
        expert_return = np.full(len(bank.episodes), np.nan)
        both = np.unique(np.concatenate([val_ids, train_ids]))
        expert_return[both] = expert_returns(bank, both, horizon)
        return cls(
            val_ids=val_ids,
            train_ids=train_ids,
            expert_return=expert_return,
            oracle=OracleValues.build(bank, val_ids, horizon),
        )

    def metrics(self, val: Rollout, train_plans: Rollout) -> dict[str, float]:
        """The x-Expert ratios, the generalisation gap and the Oracle's agreement and regret."""
        val_ratio = x_expert(val.total_reward, self.expert_return[val.episode])
        train_ratio = x_expert(train_plans.total_reward, self.expert_return[train_plans.episode])
        return {
            "val/x_expert": val_ratio,
            "val/oracle_agreement": self.oracle.agreement(val),
            "val/regret": self.oracle.regret(val),
            "train_plans/x_expert": train_ratio,
            "train_plans/reward_mean": float(train_plans.total_reward.mean()),
            "generalisation_gap": train_ratio - val_ratio,
        }


def module_rtg_curve(
    module: L.LightningModule, datamodule: TrajectoryDataModule, targets: tuple[float, ...]
) -> RTGCurve:
    """The greedy :class:`RTGCurve` of ``module`` (a return-conditioned policy module) on the
    data module's validation episodes, with the model in eval mode."""
    env = BatchedEnv(
        datamodule.bank, horizon=module.horizon, max_depth=module.max_depth, images=module.images
    )
    was_training = module.training
    module.eval()
    try:
        with torch.no_grad():
            return rtg_curve(
                lambda target_return: module.policy(0.0, target_return),
                env,
                datamodule.val_episode_ids,
                targets,
                module.hparams.seed,
                datamodule.val_batch_size,
            )
    finally:
        module.train(was_training)


class RTGSensitivity(Callback):
    """Logs the RTG curve's metrics after every ``every_n_epochs``-th validation."""

    def __init__(self, config: DiagnosticsConfig) -> None:
        self.config = config

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        every = self.config.rtg_every_n_epochs
        if (
            trainer.sanity_checking
            or not every
            or not self.config.rtg_targets
            or not pl_module.conditions_on_return
            or (trainer.current_epoch + 1) % every
        ):
            return
        curve = module_rtg_curve(pl_module, trainer.datamodule, self.config.rtg_targets)
        pl_module.log_dict(curve.metrics())
