"""``activeview fit --config <experiment.yaml> [--key value ...]``: train, evaluate, track.

Built on LightningCLI: an experiment YAML has the blocks ``model`` (a LightningModule by class
path), ``data`` (:class:`TrajectoryDataModule`), ``trainer``, ``online`` (the online stage, null
for offline training), ``evaluation`` (of the best checkpoint after training, null to skip),
``tracking`` (MLflow), ``diagnostics`` (the RTG curve) and ``ckpt_path`` (resume). The data
module's context, horizon, observation keys, depth range and batch kind are linked from the
model, so they are set in one place. This module only wires the CLI;
:func:`activeview.training.fit.run_fit` does the run.
"""

from __future__ import annotations

import warnings
from operator import attrgetter
from pathlib import Path
from typing import Any

import lightning as L
from jsonargparse import ArgumentError
from lightning.pytorch.callbacks import Callback
from lightning.pytorch.cli import LightningCLI
from lightning.pytorch.utilities import rank_zero_only

from activeview.cli.arguments import config_error, nest_null_overrides
from activeview.data.storage import read_manifest
from activeview.tracking import (
    TrackingConfig,
    dataset_tags,
    ensure_experiment,
    flatten_params,
    log_dataset,
    log_params,
    log_text,
    make_logger,
    mark_stale_runs,
    open_client,
    process_tags,
    reopen_run,
    resolve_tracking_uri,
    run_tags,
    scoped_tracking_uri,
)
from activeview.training.checkpoints import LAST_CHECKPOINT, checkpoint_callbacks, resume_meta
from activeview.training.datamodule import TrajectoryDataModule
from activeview.training.diagnostics import DiagnosticsConfig, RTGSensitivity
from activeview.training.fit import EvaluationConfig, FitResult, check_heldout_starts, run_fit
from activeview.training.online import OnlineConfig, OnlineFinetuning
from activeview.training.precision import native_cpu_bf16, resolve_precision, trains_on_cpu
from activeview.training.signals import StopOnSignal
from activeview.utils.errors import ConfigError


class ActiveViewCLI(LightningCLI):
    """LightningCLI with the online, evaluation and tracking blocks and the model-data links."""

    def add_arguments_to_parser(self, parser) -> None:
        parser.add_argument("--online", type=OnlineConfig | None, default=None)
        parser.add_argument(
            "--evaluation", type=EvaluationConfig | None, default=EvaluationConfig()
        )
        parser.add_argument("--tracking", type=TrackingConfig, default=TrackingConfig())
        parser.add_argument("--diagnostics", type=DiagnosticsConfig, default=DiagnosticsConfig())
        parser.add_argument("--ckpt_path", type=str | None, default=None)
        # One seed per run (its MLflow tag): the offline buffer, batches, dropout and rollouts.
        for target in ("data.seed", "model.init_args.seed"):
            parser.link_arguments("seed_everything", target, compute_fn=run_seed)
        for target, source in (
            ("context", "context"),
            ("horizon", "horizon"),
            ("keys", "observation_keys"),
            ("max_depth", "max_depth"),
            ("view_sizes", "view_sizes"),
            ("batch_kind", "batch_kind"),
        ):
            parser.link_arguments(
                "model", f"data.{target}", compute_fn=attrgetter(source), apply_on="instantiate"
            )

    def instantiate_classes(self) -> None:
        try:
            super().instantiate_classes()
        except ValueError as error:
            # The configs' own checks raise ValueError; jsonargparse nests them in many lines.
            message = config_error(str(error), self.config)
            raise ConfigError(f"invalid experiment config: {message}") from None

    def instantiate_trainer(self, **kwargs: Any) -> L.Trainer:
        config = self.config_init
        trainer_config = dict(self._get(self.config_init, "trainer", default={}))
        trainer_config["precision"] = resolve_precision(
            trainer_config.get("precision"),
            trains_on_cpu(trainer_config.get("accelerator")),
            native_cpu_bf16(),
        )
        if config.online is not None:
            config.online.check_max_epochs(trainer_config.get("max_epochs"))
            config.online.check_module(self.model)
        if self.model.needs_teacher and self.datamodule.teacher is None:
            raise ConfigError(
                "model.teacher_weight or model.online_teacher_weight is above 0, but "
                "data.teacher is null: set data.teacher: oracle"
            )
        # A missing dataset fails here, before a tracking run is created for it.
        manifest = read_manifest(Path(self.datamodule.dataset))
        resume = resume_meta(config.ckpt_path, self.model, manifest["world_hash"])
        callbacks = [*(trainer_config.get("callbacks") or []), *self._online_callbacks()]
        if config.diagnostics.rtg_every_n_epochs:
            callbacks.append(RTGSensitivity(config.diagnostics))
        if trainer_config.get("fast_dev_run"):
            # A smoke test: Lightning turns logging and checkpointing off, so record no run.
            return self.trainer_class(**trainer_config | {"logger": False, "callbacks": callbacks})
        logger = make_logger(
            config.tracking,
            run_tags(
                method=self.model.hparams.method,
                categories=list(self.datamodule.categories or []),
                observation=self.model.observation_name,
                seed=int(config.seed_everything),
            )
            | dataset_tags(manifest)
            | process_tags()
            | {"trainer_precision": trainer_config["precision"]},
            run_id=resume.get("run_id"),
        )
        # After the store is found reachable, before its run is created (at logger.run_id).
        check_heldout_starts(self.datamodule, config.evaluation)
        if rank_zero_only.rank == 0:
            tidy_store(config.tracking, resume.get("run_id"))
        # Only rank 0 has an MLflow run; ModelCheckpoint broadcasts rank 0's dirpath at setup.
        directory = Path(config.tracking.root) / "checkpoints" / (logger.run_id or "rank-0")
        callbacks += [*checkpoint_callbacks(directory), StopOnSignal(directory / LAST_CHECKPOINT)]
        return self.trainer_class(**trainer_config | {"logger": logger, "callbacks": callbacks})

    def _online_callbacks(self) -> list[Callback]:
        config = self.config_init
        if config.online is None:
            return []
        return [OnlineFinetuning(config.online, seed=int(config.seed_everything))]


def tidy_store(tracking: TrackingConfig, resumed_run: str | None) -> None:
    """Mark the runs of killed fits KILLED, and set the run being resumed RUNNING again."""
    uri, artifact_location = resolve_tracking_uri(tracking)
    client = open_client(uri)
    mark_stale_runs(client, ensure_experiment(client, tracking.experiment, artifact_location))
    if resumed_run is not None:
        reopen_run(client, resumed_run, uri)


def run_seed(seed_everything: int | bool) -> int:
    if isinstance(seed_everything, bool):
        raise ValueError(
            "seed_everything must be an integer (it seeds data, model and rollouts, and tags "
            f"the run), got {seed_everything}"
        )
    return int(seed_everything)


def build_cli(args: list[str]) -> ActiveViewCLI:
    """Parse ``args`` and instantiate everything; config errors surface as ConfigError."""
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
        raise ConfigError(f"invalid experiment config: {config_error(str(error))}") from None


def fit(args: list[str]) -> FitResult | None:
    """Run ``activeview fit`` with command-line ``args``: train, log, evaluate.

    Returns None on the other DDP ranks and for a ``fast_dev_run`` (which records nothing).
    """
    with scoped_tracking_uri():
        cli = build_cli(args)
        trainer, config = cli.trainer, cli.config_init
        if trainer.fast_dev_run:
            trainer.fit(cli.model, datamodule=cli.datamodule)
            return None
        if cli.config.ckpt_path is None:  # a resumed run already has its params and config
            log_params(trainer.logger, flatten_params(cli.config.as_dict()))
            log_text(trainer.logger, cli.parser.dump(cli.config, skip_none=False), "config.yaml")
            dataset = Path(cli.datamodule.dataset)
            log_dataset(trainer.logger, dataset, read_manifest(dataset))
        return run_fit(
            trainer,
            cli.model,
            cli.datamodule,
            config.evaluation,
            config.ckpt_path,
            log_model=config.tracking.log_model,
            diagnostics=config.diagnostics,
        )
