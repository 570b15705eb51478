"""One training run once its config is parsed: fit, keep the checkpoints, evaluate the best one.

``activeview fit`` (:mod:`activeview.cli.fit`) builds the trainer, the module and the data module
from an experiment YAML; :func:`run_fit` trains them, logs the checkpoints to the MLflow run and,
with an ``evaluation:`` block, evaluates the best checkpoint (and the one that left the offline
stage) on the held-out plans, logging each report, its metrics and two figures.
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import lightning as L
import torch
from lightning.pytorch.loggers import MLFlowLogger
from lightning.pytorch.utilities.exceptions import SIGTERMException

from activeview.data import load_bank
from activeview.data.bank import SceneBank
from activeview.envs import BatchedEnv, select_episodes
from activeview.evaluation.evaluate import format_table
from activeview.evaluation.figures import plot_episode, plot_reward_histograms, plot_rtg_curve
from activeview.evaluation.report import EvaluationReport
from activeview.evaluation.rollout import rollout
from activeview.tracking import log_file, log_json, log_plot, log_pytorch_model
from activeview.training.checkpoints import BEST_CHECKPOINT, LAST_CHECKPOINT, load_module
from activeview.training.datamodule import TrajectoryDataModule
from activeview.training.diagnostics import (
    DEFAULT_DIAGNOSTICS,
    DiagnosticsConfig,
    module_rtg_curve,
)
from activeview.training.online import OFFLINE_CHECKPOINT
from activeview.training.policy_module import PolicyModule, evaluate_module
from activeview.training.signals import TrainingStopped, stop_callback, stopped
from activeview.world.config import SPLITS


@dataclass(frozen=True)
class EvaluationConfig:
    """Evaluation of the best checkpoint once training ends (the ``evaluation:`` block).

    Args:
        split: the floor plans to evaluate on (the paper: the held-out test plans).
        episodes: episodes drawn from the split (repeating when the split has fewer).
        seed: seeds the episode choice.
        offline_stage: also evaluate the model that left the offline stage (``offline.ckpt``
            of an online run, e.g. DT-Offline for DT-Online-Expert), logged as ``<split>_offline``.
    """

    split: str = "test"
    episodes: int = 1000
    seed: int = 0
    offline_stage: bool = True

    def __post_init__(self) -> None:
        if self.split not in SPLITS:
            raise ValueError(f"evaluation.split must be one of {', '.join(SPLITS)}")
        if self.episodes < 1:
            raise ValueError(f"evaluation.episodes must be >= 1, got {self.episodes}")


@dataclass(frozen=True)
class FitResult:
    """What a finished ``activeview fit`` produced (on rank 0).

    ``offline_checkpoint`` is the model that left the offline stage (None without an online
    stage); the two reports are their evaluations (None without an ``evaluation`` block).
    """

    run_id: str
    best_checkpoint: Path
    offline_checkpoint: Path | None
    report: EvaluationReport | None
    offline_report: EvaluationReport | None


def run_fit(
    trainer: L.Trainer,
    module: PolicyModule,
    datamodule: TrajectoryDataModule,
    evaluation: EvaluationConfig | None,
    ckpt_path: str | None = None,
    log_model: bool = True,
    diagnostics: DiagnosticsConfig = DEFAULT_DIAGNOSTICS,
) -> FitResult | None:
    """Train (resuming from ``ckpt_path``), log the checkpoints, the final model's RTG curve
    (``diagnostics``) and (with ``log_model``) the network as an MLflow model, evaluate; None
    off rank 0.

    Raises :class:`TrainingStopped` after SIGTERM or SIGINT, with the run marked KILLED.
    """
    stop = stop_callback(trainer)
    try:
        with stop.catching_signals() if stop is not None else nullcontext():
            # Weights only, as every activeview load: a crafted checkpoint cannot run code.
            trainer.fit(module, datamodule=datamodule, ckpt_path=ckpt_path, weights_only=True)
    except (TrainingStopped, SIGTERMException) as error:
        if stop is None:
            raise
        if trainer.is_global_zero and isinstance(trainer.logger, MLFlowLogger):
            # Lightning has just marked it FAILED; a stopped run can be resumed, not debugged.
            trainer.logger.experiment.set_terminated(trainer.logger.run_id, "KILLED")
        raise (error if isinstance(error, TrainingStopped) else stopped(trainer, stop)) from None
    if not trainer.is_global_zero:
        return None
    logger: MLFlowLogger = trainer.logger
    directory = Path(trainer.checkpoint_callback.dirpath)
    best, offline = directory / BEST_CHECKPOINT, directory / OFFLINE_CHECKPOINT
    for path in (best, directory / LAST_CHECKPOINT, offline):
        if path.is_file():
            log_file(logger, path, "checkpoints")
    offline = offline if offline.is_file() else None
    if diagnostics.rtg_targets and module.conditioned_on_return:
        log_rtg_curve(logger, module, datamodule, diagnostics.rtg_targets, trainer.global_step)
    if not best.is_file():  # no validation ran (e.g. trainer.limit_val_batches 0)
        best = directory / LAST_CHECKPOINT
    if log_model:
        log_network(logger, load_module(best, datamodule.world_hash), datamodule)
    report = offline_report = None
    if evaluation is not None:
        # With views always: the trajectory strip shows them, whatever the policy reads.
        bank = load_bank(datamodule.dataset, datamodule.categories, [evaluation.split])
        report = evaluate_and_log(best, bank, datamodule.world_hash, evaluation, logger)
        print(format_table(report))
        if offline is not None and evaluation.offline_stage:
            offline_report = evaluate_and_log(
                offline, bank, datamodule.world_hash, evaluation, logger, stage="offline"
            )
            print(format_table(offline_report))
    return FitResult(logger.run_id, best, offline, report, offline_report)


def log_network(
    logger: MLFlowLogger, module: PolicyModule, datamodule: TrajectoryDataModule
) -> None:
    """Log ``module``'s network as the MLflow model ``model`` of the run, its signature
    inferred from two windows of the training batches (``mlflow.pytorch.load_model`` reads it)."""
    exported = module.exported_network()
    if exported is None:
        return
    network, keys = exported
    batch = next(iter(datamodule.train_dataloader()))
    example = {key: batch[key][:2] for key in keys if key in batch}
    network.eval()
    with torch.no_grad():
        output = network(example)
    inputs = {key: value.numpy() for key, value in example.items()}
    log_pytorch_model(logger, network, inputs, output.numpy())


def log_rtg_curve(
    logger: MLFlowLogger,
    module: PolicyModule,
    datamodule: TrajectoryDataModule,
    targets: tuple[float, ...],
    step: int,
) -> None:
    """Log the ``rtg/...`` metrics of ``module``'s RTG curve on the validation episodes at
    ``step``, and its figure ``figures/val_rtg_curve.png``."""
    curve = module_rtg_curve(module, datamodule, targets)
    logger.log_metrics(curve.metrics(), step=step)
    log_plot(logger, partial(plot_rtg_curve, curve), "figures/val_rtg_curve.png")


def evaluate_and_log(
    path: Path,
    bank: SceneBank,
    world_hash: str,
    config: EvaluationConfig,
    logger: MLFlowLogger,
    stage: str = "",
) -> EvaluationReport:
    """Evaluate the checkpoint at ``path`` on ``config.split`` of ``bank``; log report, figures.

    A ``stage`` (e.g. "offline") names a checkpoint other than the run's best one: its policy
    name, artifacts and metrics carry it as a suffix (``test_offline/reward_mean``).
    """
    module = load_module(path, world_hash)
    name = f"{module.hparams.method}@{stage}" if stage else module.hparams.method
    report = evaluate_module(module, bank, name, config.split, config.episodes, config.seed)
    report = report.renamed(name, checkpoint=path.name)
    key = f"{config.split}_{stage}" if stage else config.split
    log_json(logger, report.to_json(), f"evaluation/{key}.json")
    logger.log_metrics(report.metrics(key))
    histograms = {name: report.overall.histogram}
    log_plot(logger, partial(plot_reward_histograms, histograms), f"figures/{key}_rewards.png")
    episode = select_episodes(bank, split=config.split)[:1]
    env = BatchedEnv(bank, horizon=module.horizon, max_depth=module.max_depth, images=module.images)
    with torch.no_grad():
        records = rollout(module.policy(), env, episode, config.seed)
    log_plot(logger, partial(plot_episode, bank, records, 0), f"figures/{key}_episode_0.png")
    return report
