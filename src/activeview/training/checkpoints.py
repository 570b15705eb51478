"""The checkpoints of a run: which are kept, what each records, and the checks before reuse.

A run keeps ``best.ckpt`` (by :data:`MONITOR`), ``last.ckpt`` (every epoch, to resume from) and,
with an online stage, ``offline.ckpt``. Every checkpoint carries an ``activeview`` record: the
world hash of the dataset it was trained on, what decides that world's observations
(:func:`observation_settings`), the categories trained on, the held-out fraction of training
starts, the observation set, the method, the module class and the MLflow run id.

Resuming needs the very world (the buffer refers to its poses) and observation set. Evaluating
needs a *compatible* world only: the same observation settings, and the categories trained on
present. Another seed or number of plans is then a transfer test, which the report records
(:func:`transfer_record`). Checkpoints written before the settings were recorded need their own
world hash.

Checkpoints are loaded with ``torch.load(weights_only=True)``, here and in Lightning's resume:
they hold only tensors and plain data (configs as dicts), so a crafted file cannot run code.
"""

from __future__ import annotations

import importlib
import io
import pickle
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lightning as L
import torch
from lightning.pytorch.callbacks import Callback, LearningRateMonitor, ModelCheckpoint

from activeview.data.storage import read_manifest
from activeview.utils.config import from_mapping
from activeview.utils.errors import UserError
from activeview.world.config import GENERATOR_VERSION, WorldConfig

META_KEY = "activeview"
MONITOR = "val/reward_mean"
BEST_CHECKPOINT = "best.ckpt"
LAST_CHECKPOINT = "last.ckpt"
# Where the modules of checkpoints written before a move now live: {old module: new module}.
MOVED_MODULES = {
    "activeview.training.dt_module": "activeview.algorithms.dt",
    "activeview.training.q_learning": "activeview.algorithms.dqn",
    "activeview.training.sac": "activeview.algorithms.sac",
    "activeview.training.reinforce": "activeview.algorithms.reinforce",
}


class CheckpointError(UserError):
    """A checkpoint that is missing, unreadable or made for another setting."""


class IncompatibleWorldError(CheckpointError):
    """A checkpoint evaluated on a world whose observations mean something else."""


@dataclass(frozen=True)
class World:
    """A dataset's world as a checkpoint sees it (from its manifest)."""

    dataset: str
    world_hash: str
    settings: dict[str, Any]  # observation_settings of the manifest
    categories: tuple[str, ...]
    seed: int
    splits: dict[str, int]

    @classmethod
    def of(cls, dataset: str | Path) -> World:
        manifest = read_manifest(Path(dataset))
        world = manifest["world"]
        return cls(
            dataset=str(dataset),
            world_hash=manifest["world_hash"],
            settings=observation_settings(manifest),
            categories=tuple(world["categories"]),
            seed=int(world["seed"]),
            splits=dict(world["splits"]),
        )


def generator_version(manifest: Mapping[str, Any]) -> int | None:
    """The generator version a dataset was built with: this code's when its world hash
    recomputes to the manifest's (the hash includes the version), else unknown (None)."""
    config = from_mapping(WorldConfig, dict(manifest["world"]), "world")
    return GENERATOR_VERSION if config.scene_hash() == manifest["world_hash"] else None


def observation_settings(manifest: Mapping[str, Any]) -> dict[str, Any]:
    """What decides the meaning of a dataset's observations and actions, by dotted key: the
    camera, the pose grid's cell size and headings, the detector (its checksum and what it
    keeps) and the generator version. Floor plans, layout and episode rules may differ."""
    world = manifest["world"]
    settings = {f"camera.{key}": value for key, value in sorted(world["camera"].items())}
    settings |= {f"grid.{key}": world["grid"][key] for key in ("cell_size", "n_headings")}
    for key in ("score_threshold", "max_detections"):
        settings[f"detector.{key}"] = world["detector"][key]
    settings["detector.checksum"] = manifest["detector_checksum"]
    settings["generator_version"] = generator_version(manifest)
    return settings


def checkpoint_callbacks(directory: Path) -> list[Callback]:
    """The callbacks that keep ``best.ckpt`` and ``last.ckpt`` in ``directory``.

    Two ModelCheckpoints: one's own save_last only follows epochs that improved the best, and
    ``--ckpt_path`` must continue from the latest epoch.
    """
    return [
        ModelCheckpoint(
            dirpath=directory,
            filename=BEST_CHECKPOINT.removesuffix(".ckpt"),
            monitor=MONITOR,
            mode="max",
            save_on_train_epoch_end=True,
        ),
        ModelCheckpoint(
            dirpath=directory,
            filename=LAST_CHECKPOINT.removesuffix(".ckpt"),
            save_on_train_epoch_end=True,
            enable_version_counter=False,
        ),
        LearningRateMonitor(logging_interval="epoch"),
    ]


def write_meta(checkpoint: dict[str, Any], module: L.LightningModule) -> None:
    """Add the activeview record to a checkpoint being saved (from ``on_save_checkpoint``)."""
    datamodule = module.trainer.datamodule
    cls = type(module)
    world = World.of(datamodule.dataset)
    checkpoint[META_KEY] = {
        "world_hash": datamodule.world_hash,
        "dataset": str(datamodule.dataset),
        "observation_settings": world.settings,
        "categories": list(datamodule.categories or world.categories),
        "world_seed": world.seed,
        "world_splits": world.splits,
        "heldout_fraction": datamodule.heldout_fraction,
        "observation": module.observation_name,
        "method": module.hparams.method,
        "module": f"{cls.__module__}.{cls.__qualname__}",
        "run_id": getattr(module.logger, "run_id", None),
    }


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """The content of an activeview checkpoint, read as tensors and plain data only."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(
            f"checkpoint {path} does not exist: pass a .ckpt written by activeview fit "
            "(e.g. mlruns/checkpoints/<run id>/last.ckpt)"
        )
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        # What the weights-only unpickler raises both for garbage and for any object it would
        # have to build (the way a crafted pickle runs code): the two are not told apart.
        raise CheckpointError(
            f"checkpoint {path} is not readable as weights and plain data: it is damaged, not a "
            "checkpoint, or holds objects that could run code (never loaded); use a checkpoint "
            "written by activeview fit"
        ) from None
    except Exception as error:  # torch raises many types for a damaged file
        raise CheckpointError(
            f"checkpoint {path} is not readable ({type(error).__name__}): it is damaged or not "
            "a checkpoint; use another one, e.g. last.ckpt of the same run"
        ) from None
    if not isinstance(checkpoint, dict) or META_KEY not in checkpoint:
        raise CheckpointError(f"{path} was not written by activeview fit: it has no run record")
    return checkpoint


def checkpoint_meta(path: str | Path) -> dict[str, Any]:
    return load_checkpoint(path)[META_KEY]


def check_world(meta: dict[str, Any], path: str | Path, world: World | str) -> None:
    """Refuse a checkpoint for a world hash other than its own, or for a :class:`World` whose
    observations differ (any other world, for a checkpoint that does not record them). The
    settings are compared even on the same world hash: it leaves the detector out."""
    world_hash = world if isinstance(world, str) else world.world_hash
    if isinstance(world, str) or "observation_settings" not in meta:
        if meta["world_hash"] == world_hash:
            return
        raise CheckpointError(
            f"checkpoint {path} was trained on another world ({meta['dataset']}, world hash "
            f"{meta['world_hash']}), not this dataset's ({world_hash}): use a checkpoint of "
            "this world or the dataset it was trained on"
        )
    where = f"checkpoint {path} cannot be evaluated on {world.dataset}"
    for key, trained in meta["observation_settings"].items():
        value = world.settings.get(key)
        if trained is None or value != trained:
            raise IncompatibleWorldError(
                f"{where}: {key} differs (checkpoint {_unknown(trained)}, dataset "
                f"{_unknown(value)}); use a world built with the checkpoint's {key}"
            )
    absent = [category for category in meta["categories"] if category not in world.categories]
    if absent:
        raise IncompatibleWorldError(
            f"{where}: categories differ (checkpoint trained on {', '.join(meta['categories'])}, "
            f"dataset holds {', '.join(world.categories)}); use a world with "
            f"{', '.join(absent)}"
        )


def _unknown(value: Any) -> Any:
    return "unknown" if value is None else value


def transfer_record(meta: dict[str, Any], world: World) -> dict[str, Any] | None:
    """What an evaluation on a compatible world other than the checkpoint's transfers from
    and to (None on its own world); evaluation reports carry it as ``transfer``."""
    if meta["world_hash"] == world.world_hash:
        return None
    return {
        "checkpoint_world": {
            "world_hash": meta["world_hash"],
            "dataset": meta["dataset"],
            "seed": meta.get("world_seed"),
            "splits": meta.get("world_splits"),
        },
        "world": {
            "world_hash": world.world_hash,
            "dataset": world.dataset,
            "seed": world.seed,
            "splits": world.splits,
        },
    }


def resume_meta(
    ckpt_path: str | None, module: L.LightningModule, world_hash: str
) -> dict[str, Any]:
    """The record of a checkpoint to resume ``module``'s training from ({} for none), refused
    for another world or another observation set than the module's."""
    if ckpt_path is None:
        return {}
    meta = checkpoint_meta(ckpt_path)
    check_world(meta, ckpt_path, world_hash)
    if meta["observation"] != module.observation_name:
        raise CheckpointError(
            f"checkpoint {ckpt_path} uses observations {meta['observation']}, this config "
            f"{module.observation_name}: set the same model.observation encoders as the checkpoint"
        )
    return meta


def current_class_path(class_path: str) -> str:
    """``class_path`` with its module renamed by :data:`MOVED_MODULES` when it moved."""
    module, _, name = class_path.rpartition(".")
    return f"{MOVED_MODULES.get(module, module)}.{name}"


def load_module(path: str | Path, world: World | str) -> L.LightningModule:
    """The trained module of a checkpoint (eval mode, CPU), refused by :func:`check_world`:
    a world hash admits that world only, a :class:`World` any compatible one."""
    checkpoint = load_checkpoint(path)
    meta = checkpoint[META_KEY]
    check_world(meta, path, world)
    class_path = current_class_path(meta["module"])
    module_class = _policy_module_class(class_path, path)
    hparams = checkpoint.get("hyper_parameters") or {}
    if "_class_path" in hparams:  # LightningCLI's record, which Lightning re-instantiates from
        hparams["_class_path"] = current_class_path(hparams["_class_path"])
    buffer = io.BytesIO()
    torch.save(checkpoint, buffer)
    buffer.seek(0)
    module = module_class.load_from_checkpoint(buffer, map_location="cpu", weights_only=True)
    return module.eval()


def _policy_module_class(class_path: str, path: str | Path) -> type[L.LightningModule]:
    """The class a checkpoint names, which must be one of activeview's policy modules."""
    # Imported here: policy_module imports this module to write the run record.
    from activeview.training.policy_module import PolicyModule

    module_path, _, name = class_path.rpartition(".")
    module_class = None
    if module_path.split(".")[0] == "activeview":
        try:
            module_class = getattr(importlib.import_module(module_path), name, None)
        except ImportError:
            module_class = None
    if not (isinstance(module_class, type) and issubclass(module_class, PolicyModule)):
        raise CheckpointError(
            f"checkpoint {path} names the module class {class_path}, which is not an activeview "
            "policy module: use a checkpoint written by activeview fit"
        )
    return module_class
