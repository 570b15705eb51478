"""The checkpoints of a run: which are kept, what each records, and the checks before reuse.

A run keeps ``best.ckpt`` (by :data:`MONITOR`), ``last.ckpt`` (every epoch, to resume from) and,
with an online stage, ``offline.ckpt``. Every checkpoint carries an ``activeview`` record: the
world hash of the dataset it was trained on, the observation set, the method, the module class
and the MLflow run id. Resuming or evaluating with another world or observation set is refused,
since the weights would silently mean something else.

Checkpoints are loaded with ``torch.load(weights_only=True)``, here and in Lightning's resume:
they hold only tensors and plain data (configs as dicts), so a crafted file cannot run code.
"""

from __future__ import annotations

import importlib
import io
import pickle
from pathlib import Path
from typing import Any

import lightning as L
import torch
from lightning.pytorch.callbacks import Callback, LearningRateMonitor, ModelCheckpoint

from activeview.utils.errors import UserError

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
    checkpoint[META_KEY] = {
        "world_hash": datamodule.world_hash,
        "dataset": str(datamodule.dataset),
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


def check_world(meta: dict[str, Any], path: str | Path, world_hash: str) -> None:
    """Refuse a checkpoint trained on another world."""
    if meta["world_hash"] != world_hash:
        raise CheckpointError(
            f"checkpoint {path} was trained on another world ({meta['dataset']}, world hash "
            f"{meta['world_hash']}), not this dataset's ({world_hash}): use a checkpoint of "
            "this world or the dataset it was trained on"
        )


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


def load_module(path: str | Path, world_hash: str) -> L.LightningModule:
    """The trained module of a checkpoint (eval mode, CPU), refused for another world."""
    checkpoint = load_checkpoint(path)
    meta = checkpoint[META_KEY]
    check_world(meta, path, world_hash)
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
