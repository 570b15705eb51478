"""``activeview fit --config <experiment.yaml> [--key value ...]``: train, evaluate, track.

Built on LightningCLI: an experiment YAML has the blocks ``model`` (a LightningModule by class
path), ``data`` (:class:`TrajectoryDataModule`), ``trainer``, ``online`` (the online stage, null
for offline training), ``evaluation`` (of the best checkpoint after training, null to skip),
``tracking`` (MLflow) and ``ckpt_path`` (resume). The data module's context, horizon,
observation keys, depth range and batch kind are linked from the model, so they are set in one
place.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from operator import attrgetter
from pathlib import Path
from typing import Any

import lightning as L
import mlflow
import torch
from jsonargparse import ArgumentError, Namespace
from lightning.pytorch.callbacks import Callback, LearningRateMonitor, ModelCheckpoint
from lightning.pytorch.cli import LightningCLI
from lightning.pytorch.loggers import MLFlowLogger

from activeview.data import load_bank
from activeview.data.bank import SceneBank
from activeview.data.storage import read_manifest
from activeview.envs import BatchedEnv, select_episodes
from activeview.evaluation.evaluate import format_table
from activeview.evaluation.figures import plot_episode, plot_reward_histograms
from activeview.evaluation.rollout import rollout
from activeview.training.checkpoints import check_compatible, checkpoint_meta, load_module
from activeview.training.datamodule import TrajectoryDataModule
from activeview.training.online import OFFLINE_CHECKPOINT, OnlineConfig, OnlineFinetuning
from activeview.training.policy_module import evaluate_module
from activeview.training.tracking import (
    TrackingConfig,
    flatten_params,
    log_file,
    log_json,
    log_params,
    make_logger,
    run_tags,
)
from activeview.world.config import SPLITS

MONITOR = "val/reward_mean"
BEST_CHECKPOINT = "best.ckpt"
LAST_CHECKPOINT = "last.ckpt"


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


class ActiveViewCLI(LightningCLI):
    """LightningCLI with the online, evaluation and tracking blocks and the model-data links."""

    def add_arguments_to_parser(self, parser) -> None:
        parser.add_argument("--online", type=OnlineConfig | None, default=None)
        parser.add_argument(
            "--evaluation", type=EvaluationConfig | None, default=EvaluationConfig()
        )
        parser.add_argument("--tracking", type=TrackingConfig, default=TrackingConfig())
        parser.add_argument("--ckpt_path", type=str | None, default=None)
        # One seed per run (its MLflow tag): the offline buffer, batches, dropout and rollouts.
        for target in ("data.seed", "model.init_args.seed"):
            parser.link_arguments("seed_everything", target, compute_fn=run_seed)
        for target, source in (
            ("context", "context"),
            ("horizon", "horizon"),
            ("keys", "observation_keys"),
            ("max_depth", "max_depth"),
            ("batch_kind", "batch_kind"),
        ):
            parser.link_arguments(
                "model", f"data.{target}", compute_fn=attrgetter(source), apply_on="instantiate"
            )

    def instantiate_classes(self) -> None:
        try:
            super().instantiate_classes()
        except ValueError as error:
            if "Given value:" not in str(error):  # ours, already one line
                raise
            # jsonargparse nests a validator's message in union-type reports (many lines).
            message = config_error(str(error), self.config)
            raise ValueError(f"invalid experiment config: {message}") from None

    def instantiate_trainer(self, **kwargs: Any) -> L.Trainer:
        config = self.config_init
        trainer_config = dict(self._get(self.config_init, "trainer", default={}))
        if config.online is not None:
            config.online.check_max_epochs(trainer_config.get("max_epochs"))
        # A missing dataset fails here, before a tracking run is created for it.
        world_hash = read_manifest(Path(self.datamodule.dataset))["world_hash"]
        resume = resume_meta(config.ckpt_path, self.model, world_hash)
        if trainer_config.get("fast_dev_run"):
            # A smoke test: Lightning turns logging and checkpointing off, so record no run.
            trainer_config["logger"] = False
            trainer_config["callbacks"] = [
                *(trainer_config.get("callbacks") or []),
                *self._online_callbacks(),
            ]
            return self.trainer_class(**trainer_config)
        logger = make_logger(
            config.tracking,
            run_tags(
                method=self.model.hparams.method,
                categories=list(self.datamodule.categories or []),
                observation=self.model.observation_name,
                seed=int(config.seed_everything),
            ),
            run_id=resume.get("run_id"),
        )
        # Only rank 0 has an MLflow run; ModelCheckpoint broadcasts rank 0's dirpath at setup.
        checkpoints = Path(config.tracking.root) / "checkpoints" / (logger.run_id or "rank-0")
        # Two callbacks: ModelCheckpoint's own save_last only follows epochs that improved
        # the best, and --ckpt_path must continue from the latest epoch.
        callbacks: list[Callback] = [
            ModelCheckpoint(
                dirpath=checkpoints,
                filename=BEST_CHECKPOINT.removesuffix(".ckpt"),
                monitor=MONITOR,
                mode="max",
                save_on_train_epoch_end=True,
            ),
            ModelCheckpoint(
                dirpath=checkpoints,
                filename=LAST_CHECKPOINT.removesuffix(".ckpt"),
                save_on_train_epoch_end=True,
                enable_version_counter=False,
            ),
            LearningRateMonitor(logging_interval="epoch"),
        ]
        callbacks += self._online_callbacks()
        trainer_config["callbacks"] = [*(trainer_config.get("callbacks") or []), *callbacks]
        trainer_config["logger"] = logger
        return self.trainer_class(**trainer_config)

    def _online_callbacks(self) -> list[Callback]:
        config = self.config_init
        if config.online is None:
            return []
        return [OnlineFinetuning(config.online, seed=int(config.seed_everything))]


def run_seed(seed_everything: int | bool) -> int:
    if isinstance(seed_everything, bool):
        raise ValueError(
            "seed_everything must be an integer (it seeds data, model and rollouts, and tags "
            f"the run), got {seed_everything}"
        )
    return int(seed_everything)


def resume_meta(ckpt_path: str | None, model: L.LightningModule, world_hash: str) -> dict[str, Any]:
    """The activeview record of a checkpoint to resume from, refused if it does not match."""
    if ckpt_path is None:
        return {}
    meta = checkpoint_meta(ckpt_path)
    check_compatible(meta, ckpt_path, world_hash, model.observation_name)
    return meta


def build_cli(args: list[str]) -> ActiveViewCLI:
    """Parse ``args`` and instantiate everything; config errors surface as ValueError."""
    # `args` is the whole command line here, which LightningCLI cannot know.
    warnings.filterwarnings("ignore", message="LightningCLI's args parameter")
    try:
        return ActiveViewCLI(
            L.LightningModule,
            TrajectoryDataModule,
            subclass_mode_model=True,
            run=False,
            args=nest_null_overrides(args),
            save_config_callback=None,
            parser_kwargs={"exit_on_error": False, "allow_abbrev": False},
        )
    except ArgumentError as error:
        raise ValueError(f"invalid experiment config: {config_error(str(error))}") from None


def nest_null_overrides(args: list[str]) -> list[str]:
    """``--model.init_args.a.b null`` as ``--model.init_args.a '{"b": null}'``.

    jsonargparse cannot null an optional dataclass nested in a class's ``init_args`` from its
    dotted key (it reads the value as a class path), but merges the parent's JSON form.
    """
    out: list[str] = []
    index = 0
    while index < len(args):
        key, value, used = args[index], None, 1
        if "=" in key:
            key, value = key.split("=", 1)
        elif index + 1 < len(args):
            value, used = args[index + 1], 2
        parent, _, name = key.rpartition(".")
        if value == "null" and key.startswith("--") and ".init_args." in parent:
            out += [parent, json.dumps({name: None})]
            index += used
        else:
            out.append(args[index])
            index += 1
    return out


NOISE = (
    "Does not validate against any of the Union subtypes",
    "Subtypes:",
    "Errors:",
    "Given value",
    "Expected a <class 'NoneType'>",
    "Problem with given class_path",
    "Parser key",
)


def config_error(text: str, config: Namespace | None = None) -> str:
    """A jsonargparse error report in one line: the innermost message, after its key.

    The key is the report's ``Parser key`` path, else the config entry whose value the
    innermost ``Given value`` shows (found in ``config``).
    """
    lines = [line.strip().removeprefix("- ").strip() for line in text.splitlines()]
    message = next((line for line in lines if line and not line.startswith(NOISE)), lines[0])
    keys = re.findall(r'Parser key "([^"]+)"', text)
    given = re.findall(r"^(\s*)Given value: (.*)$", text, flags=re.MULTILINE)
    if not keys and given and config is not None:
        innermost = max(given, key=lambda match: len(match[0]))[1]
        keys = [key for key, value in _walk(config, "") if str(value) == innermost][:1]
    key = ".".join(keys)
    if not key or key.rpartition(".")[2] in message:
        return message
    return f"{key}: {message}"


def _walk(namespace: Namespace, prefix: str):
    for name, value in vars(namespace).items():
        if isinstance(value, Namespace):
            yield f"{prefix}{name}", value
            yield from _walk(value, f"{prefix}{name}.")


@dataclass(frozen=True)
class FitResult:
    """What a finished ``activeview fit`` produced (on rank 0).

    ``offline_checkpoint`` is the model that left the offline stage (None without an online
    stage); the two reports are their ``evaluate`` JSON (None without an ``evaluation`` block).
    """

    run_id: str
    best_checkpoint: Path
    offline_checkpoint: Path | None
    report: dict[str, Any] | None
    offline_report: dict[str, Any] | None


def fit(args: list[str]) -> FitResult | None:
    """Run ``activeview fit`` with command-line ``args``: train, log, evaluate.

    Returns None on the other DDP ranks and for a ``fast_dev_run`` (which records nothing).
    """
    with scoped_tracking_uri():
        return _fit(args)


@contextmanager
def scoped_tracking_uri() -> Iterator[None]:
    """Undo the ``MLFLOW_TRACKING_URI`` that MLFlowLogger exports (``mlflow.set_tracking_uri``).

    Otherwise a later fit in the same process would log to this run's store, not its own.
    """
    before = os.environ.get("MLFLOW_TRACKING_URI")
    try:
        yield
    finally:
        mlflow.set_tracking_uri(before)


def _fit(args: list[str]) -> FitResult | None:
    cli = build_cli(args)
    trainer, model, datamodule, config = cli.trainer, cli.model, cli.datamodule, cli.config_init
    if trainer.fast_dev_run:
        trainer.fit(model, datamodule=datamodule)
        return None
    logger: MLFlowLogger = trainer.logger
    if cli.config.ckpt_path is None:  # a resumed run already has its params and config
        log_params(logger, flatten_params(cli.config.as_dict()))
        log_text(logger, cli.parser.dump(cli.config, skip_none=False), "config.yaml")
    trainer.fit(model, datamodule=datamodule, ckpt_path=config.ckpt_path)
    if not trainer.is_global_zero:
        return None
    directory = Path(trainer.checkpoint_callback.dirpath)
    best, offline = directory / BEST_CHECKPOINT, directory / OFFLINE_CHECKPOINT
    for path in (best, directory / LAST_CHECKPOINT, offline):
        if path.is_file():
            log_file(logger, path, "checkpoints")
    offline = offline if offline.is_file() else None
    if not best.is_file():  # no validation ran (e.g. trainer.limit_val_batches 0)
        best = directory / LAST_CHECKPOINT
    report = offline_report = None
    if config.evaluation is not None:
        # With views always: the trajectory strip shows them, whatever the policy reads.
        bank = load_bank(datamodule.dataset, datamodule.categories, [config.evaluation.split])
        report = evaluate_checkpoint(best, bank, datamodule.world_hash, config.evaluation, logger)
        print(format_table(report))
        if offline is not None and config.evaluation.offline_stage:
            offline_report = evaluate_checkpoint(
                offline, bank, datamodule.world_hash, config.evaluation, logger, stage="offline"
            )
            print(format_table(offline_report))
    return FitResult(logger.run_id, best, offline, report, offline_report)


def evaluate_checkpoint(
    path: Path,
    bank: SceneBank,
    world_hash: str,
    config: EvaluationConfig,
    logger: MLFlowLogger,
    stage: str = "",
) -> dict[str, Any]:
    """Evaluate the checkpoint at ``path`` on ``config.split`` of ``bank``; log report, figures.

    A ``stage`` (e.g. "offline") names a checkpoint other than the run's best one: its policy
    name, artifacts and metrics carry it as a suffix (``test_offline/reward_mean``).
    """
    module = load_module(path, world_hash)
    name = f"{module.hparams.method}@{stage}" if stage else module.hparams.method
    report = evaluate_module(module, bank, name, config.split, config.episodes, config.seed)
    report["checkpoint"] = path.name
    key = f"{config.split}_{stage}" if stage else config.split
    log_json(logger, report, f"evaluation/{key}.json")
    metrics = {
        f"{key}/{k}": report["overall"][k]
        for k in ("reward_mean", "recall", "precision", "failure_rate")
    }
    for category, values in report["categories"].items():
        metrics |= {
            f"{key}/{category}/reward_mean": values["reward_mean"],
            f"{key}/{category}/failure_rate": values["failure_rate"],
        }
    logger.log_metrics(metrics)
    log_plot(logger, partial(plot_reward_histograms, {name: report}), f"{key}_rewards.png")
    episode = select_episodes(bank, split=config.split)[:1]
    env = BatchedEnv(bank, horizon=module.horizon, max_depth=module.max_depth, images=module.images)
    with torch.no_grad():
        records = rollout(module.policy(), env, episode, config.seed)
    log_plot(logger, partial(plot_episode, bank, records, 0), f"{key}_episode_0.png")
    return report


def log_plot(logger: MLFlowLogger, draw: Callable[[Path], Path], name: str) -> None:
    """Draw a PNG with ``draw(path)`` in a scratch directory and log it under ``figures/``."""
    with tempfile.TemporaryDirectory() as scratch:
        log_file(logger, draw(Path(scratch) / name), "figures")


def log_text(logger: MLFlowLogger, text: str, name: str) -> None:
    with tempfile.TemporaryDirectory() as scratch:
        path = Path(scratch) / name
        path.write_text(text)
        log_file(logger, path, "")
