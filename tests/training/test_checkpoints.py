"""Checkpoints: those written before the package's layout changed still load; foreign ones don't."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest
import torch

from activeview.algorithms import DecisionTransformerModule
from activeview.data import load_bank
from activeview.training.checkpoints import (
    META_KEY,
    MOVED_MODULES,
    CheckpointError,
    checkpoint_meta,
    current_class_path,
    load_module,
)
from activeview.training.policy_module import PolicyModule, evaluate_module

# last.ckpt of `activeview fit --config configs/experiment/tiny.yaml --online null
# --trainer.max_epochs 1` on the tiny world, written by activeview 0.1.0 at commit c77dbe3, when
# the DT module lived in activeview.training.dt_module.
BEFORE_THE_MOVE = Path(__file__).parents[1] / "fixtures" / "dt_tiny_v0.1.0.ckpt"
MOVED_CLASSES = {
    "activeview.training.dt_module": "DecisionTransformerModule",
    "activeview.training.q_learning": "DQNModule",
    "activeview.training.sac": "SACModule",
    "activeview.training.reinforce": "ReinforceModule",
}


def test_a_checkpoint_written_before_the_move_loads_and_acts(tiny_dataset) -> None:
    meta = checkpoint_meta(BEFORE_THE_MOVE)
    assert meta["module"] == "activeview.training.dt_module.DecisionTransformerModule"
    module = load_module(BEFORE_THE_MOVE, meta["world_hash"])
    assert isinstance(module, DecisionTransformerModule) and not module.training
    saved = torch.load(BEFORE_THE_MOVE, map_location="cpu", weights_only=False)["state_dict"]
    for name, value in module.state_dict().items():
        torch.testing.assert_close(value, saved[name])
    bank = load_bank(tiny_dataset, splits=["test"], images=module.images)
    report = evaluate_module(module, bank, "dt", "test", episodes=4, seed=0)
    assert report.overall.episodes == 4


@pytest.mark.parametrize(("old", "name"), MOVED_CLASSES.items())
def test_every_moved_module_path_names_a_policy_module_today(old: str, name: str) -> None:
    assert old in MOVED_MODULES
    module_path, _, class_name = current_class_path(f"{old}.{name}").rpartition(".")
    cls = getattr(importlib.import_module(module_path), class_name)
    assert issubclass(cls, PolicyModule)


def test_current_class_path_keeps_unmoved_paths() -> None:
    path = "activeview.algorithms.dt.DecisionTransformerModule"
    assert current_class_path(path) == path


@pytest.mark.parametrize("class_path", ["subprocess.Popen", "activeview.data.bank.SceneBank"])
def test_a_checkpoint_naming_another_class_is_refused(tmp_path, class_path: str) -> None:
    checkpoint = torch.load(BEFORE_THE_MOVE, map_location="cpu", weights_only=False)
    checkpoint[META_KEY]["module"] = class_path
    forged = tmp_path / "forged.ckpt"
    torch.save(checkpoint, forged)
    with pytest.raises(CheckpointError, match=f"names the module class {class_path}, which is"):
        load_module(forged, checkpoint[META_KEY]["world_hash"])


def test_a_checkpoint_of_another_world_is_refused() -> None:
    with pytest.raises(CheckpointError, match="was trained on another world"):
        load_module(BEFORE_THE_MOVE, "0" * 16)


def test_a_checkpoint_without_observation_settings_needs_its_own_world(tiny_dataset) -> None:
    from dataclasses import replace

    from activeview.training.checkpoints import World

    assert "observation_settings" not in checkpoint_meta(BEFORE_THE_MOVE)
    world = World.of(tiny_dataset)
    assert isinstance(load_module(BEFORE_THE_MOVE, world), DecisionTransformerModule)
    with pytest.raises(CheckpointError, match="was trained on another world"):
        load_module(BEFORE_THE_MOVE, replace(world, world_hash="0" * 16))
