"""One training run once its config is parsed: fit, keep the checkpoints, evaluate the best one.

``activeview fit`` (:mod:`activeview.cli.fit`) builds the trainer, the module and the data module
from an experiment YAML; :func:`run_fit` trains them, logs the checkpoints to the MLflow run and,
with an ``evaluation:`` block, evaluates the best checkpoint (and the one that left the offline
stage) under both protocols: the headline split (the unseen test floor plans) and the paper's
``train-heldout`` (the training plans, from start poses no training trajectory started from),
logging each report, its metrics and figures.
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import lightning as L
import torch
from lightning.pytorch.loggers import MLFlowLogger
from lightning.pytorch.utilities.exceptions import SIGTERMException

from activeview.data import load_bank
from activeview.data.bank import SceneBank
from activeview.envs import BatchedEnv, select_episodes
from activeview.envs.episodes import EVALUATION_SPLITS, HELDOUT_SPLIT, stored_split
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
from activeview.training.online import OFFLINE_BEST_CHECKPOINT, OFFLINE_CHECKPOINT
from activeview.training.policy_module import PolicyModule, evaluate_module
from activeview.training.signals import TrainingStopped, stop_callback, stopped
from activeview.utils.errors import ConfigError


@dataclass(frozen=True)
class EvaluationConfig:
    """Evaluation of the best checkpoint once training ends (the ``evaluation:`` block).

    Args:
        split: the headline protocol: ``test`` (default, the unseen floor plans), ``val``,
            ``train`` or ``train-heldout``.
        heldout: also evaluate the paper's protocol, ``train-heldout`` (the training plans'
            held-out start poses, ``data.heldout_fraction``), with the same episodes and seed,
            logged as ``train_heldout/...`` (default true).
        episodes: episodes drawn from each split (repeating when the split has fewer).
        seed: seeds the episode choice.
        offline_stage: also evaluate the model that left the offline stage (``offline.ckpt``
            of an online run, e.g. DT-Offline for DT-Online-Expert), logged as ``<split>_offline``.
        offline_best: also evaluate the offline stage's best-validation model
            (``offline_best.ckpt`` of an online run), logged as ``<split>_offline_best``: what a
            fit of the offline stage alone would report (a preset's ``offline_from_online``).
        select_target_return: beyond the paper, for return-conditioned policies (the DT):
            evaluate each checkpoint at the first return-to-go that earns it the most on the
            validation plans, among ``diagnostics.rtg_targets`` and its own (T unless
            ``model.target_return``), logged as ``selected_target_return[_offline]``. Off
            (default): the trained target, as the paper.
    """

    split: str = "test"
    heldout: bool = True
    episodes: int = 1000
    seed: int = 0
    offline_stage: bool = True
    offline_best: bool = False
    select_target_return: bool = False

    def __post_init__(self) -> None:
        if self.split not in EVALUATION_SPLITS:
            raise ValueError(f"evaluation.split must be one of {', '.join(EVALUATION_SPLITS)}")
        if self.episodes < 1:
            raise ValueError(f"evaluation.episodes must be >= 1, got {self.episodes}")

    @property
    def splits(self) -> tuple[str, ...]:
        """The splits evaluated, the headline first."""
        extra = self.heldout and self.split != HELDOUT_SPLIT
        return (self.split, HELDOUT_SPLIT) if extra else (self.split,)


OFFLINE_BEST_STAGE = "offline_best"


def metric_key(split: str, stage: str = "") -> str:
    """The metric prefix and artifact stem of an evaluation (``train_heldout_offline``)."""
    key = split.replace("-", "_")
    return f"{key}_{stage}" if stage else key


@dataclass(frozen=True)
class FitResult:
    """What a finished ``activeview fit`` produced (on rank 0).

    ``offline_checkpoint`` is the model that left the offline stage (None without an online
    stage); the two reports are their evaluations on the headline split (None without an
    ``evaluation`` block), and ``reports`` every evaluation by its :func:`metric_key`.
    """

    run_id: str
    best_checkpoint: Path
    offline_checkpoint: Path | None
    report: EvaluationReport | None
    offline_report: EvaluationReport | None
    reports: dict[str, EvaluationReport] = field(default_factory=dict)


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
    offline_best = directory / OFFLINE_BEST_CHECKPOINT
    logged = [best, directory / LAST_CHECKPOINT, offline]
    if evaluation is not None and evaluation.offline_best:  # in the store where it is evaluated
        logged.append(offline_best)
    for path in logged:
        if path.is_file():
            log_file(logger, path, "checkpoints")
    offline = offline if offline.is_file() else None
    if diagnostics.rtg_targets and module.conditions_on_return:
        log_rtg_curve(logger, module, datamodule, diagnostics.rtg_targets, trainer.global_step)
    if not best.is_file():  # no validation ran (e.g. trainer.limit_val_batches 0)
        best = directory / LAST_CHECKPOINT
    if log_model:
        log_network(logger, load_module(best, datamodule.world_hash), datamodule)
    reports: dict[str, EvaluationReport] = {}
    if evaluation is not None:
        stages = [(best, "")]
        if offline is not None and evaluation.offline_stage:
            stages.append((offline, "offline"))
        if offline is not None and evaluation.offline_best:
            stages.append((offline_best, OFFLINE_BEST_STAGE))
        targets = {stage: None for _, stage in stages}
        if evaluation.select_target_return and module.conditions_on_return:
            for path, stage in stages:
                targets[stage] = select_target_return(path, datamodule, diagnostics.rtg_targets)
                key = f"selected_target_return_{stage}" if stage else "selected_target_return"
                logger.log_metrics({key: targets[stage]})
        for split in evaluation.splits:
            bank = evaluation_bank(datamodule, split)
            for path, stage in stages:
                report = evaluate_and_log(
                    path, bank, datamodule, split, evaluation, logger, stage, targets[stage]
                )
                reports[metric_key(split, stage)] = report
                print(format_table(report))
    headline = metric_key(evaluation.split) if evaluation is not None else ""
    return FitResult(
        logger.run_id,
        best,
        offline,
        reports.get(headline),
        reports.get(metric_key(headline, "offline")),
        reports,
    )


def check_heldout_starts(
    datamodule: TrajectoryDataModule, evaluation: EvaluationConfig | None
) -> None:
    """Refuse, before training, a run whose final evaluation would find no held-out start."""
    if evaluation is None or HELDOUT_SPLIT not in evaluation.splits:
        return
    datamodule.setup("fit")  # what fit does first; its later call does nothing
    if datamodule.heldout_episode_ids.size == 0:
        raise ConfigError(
            f"data.heldout_fraction {datamodule.heldout_fraction} holds out no start pose of "
            f"{datamodule.dataset}'s training plans, which evaluation.heldout evaluates: raise "
            "data.heldout_fraction or set evaluation.heldout false"
        )


def evaluation_bank(datamodule: TrajectoryDataModule, split: str) -> SceneBank:
    """The bank to evaluate ``split`` on, of the trained categories.

    The training plans are the data module's bank already (with what the policy reads); other
    splits are loaded with views always, for the trajectory strip, whatever the policy reads,
    at the data module's view sizes and with its cached features attached (else every policy
    would load them).
    """
    if stored_split(split) == "train":
        return datamodule.bank
    return load_bank(
        datamodule.dataset,
        datamodule.categories,
        [split],
        features=list(datamodule.bank.features),
        view_sizes=datamodule.view_sizes,
    )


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


def select_target_return(
    path: Path, datamodule: TrajectoryDataModule, targets: tuple[float, ...]
) -> float:
    """The first return-to-go, among ``targets`` and the checkpoint's own, at which the
    checkpoint at ``path`` earns the most on the validation episodes."""
    module = load_module(path, datamodule.world_hash)
    own = module.hparams.target_return
    candidates = {*targets, float(module.horizon if own is None else own)}
    return module_rtg_curve(module, datamodule, tuple(sorted(candidates))).best_target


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
    datamodule: TrajectoryDataModule,
    split: str,
    config: EvaluationConfig,
    logger: MLFlowLogger,
    stage: str = "",
    target_return: float | None = None,
) -> EvaluationReport:
    """Evaluate the checkpoint at ``path`` on ``split`` of ``bank``; log report, figures (the
    trajectory strip where ``bank`` has views).

    A ``stage`` (e.g. "offline") names a checkpoint other than the run's best one: its policy
    name, artifacts and metrics carry it as a suffix (``test_offline/reward_mean``).
    ``target_return`` replaces a return-conditioned module's first return-to-go.
    """
    module = load_module(path, datamodule.world_hash)
    if target_return is not None:
        module.hparams.target_return = target_return
    fraction = datamodule.heldout_fraction
    name = f"{module.hparams.method}@{stage}" if stage else module.hparams.method
    report = evaluate_module(
        module, bank, name, split, config.episodes, config.seed, heldout_fraction=fraction
    )
    report = report.renamed(name, checkpoint=path.name)
    key = metric_key(split, stage)
    log_json(logger, report.to_json(), f"evaluation/{key}.json")
    logger.log_metrics(report.metrics(key))
    histograms = {name: report.overall.histogram}
    log_plot(logger, partial(plot_reward_histograms, histograms), f"figures/{key}_rewards.png")
    if not bank.has_images:
        return report
    episode = select_episodes(bank, datamodule.categories, split, fraction)[:1]
    env = BatchedEnv(bank, horizon=module.horizon, max_depth=module.max_depth, images=module.images)
    with torch.no_grad():
        records = rollout(module.policy(), env, episode, config.seed)
    log_plot(logger, partial(plot_episode, bank, records, 0), f"figures/{key}_episode_0.png")
    return report
