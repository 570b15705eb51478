import dataclasses

import pytest
import torch

from activeview.detection.centernet import CenterNet, CenterNetConfig
from activeview.detection.checkpoint import save_detector
from activeview.world.catalog import OBJECT_CLASSES
from activeview.world.config import load_world_config


@pytest.fixture(scope="session")
def untrained_weights(tmp_path_factory):
    """A randomly initialised detector: build mechanics do not depend on detection quality."""
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("detector") / "untrained.pt"
    save_detector(CenterNet(CenterNetConfig()), OBJECT_CLASSES, path, {"note": "test"})
    return path


@pytest.fixture(scope="session")
def micro_config(untrained_weights):
    """One small bathroom per train/test split."""
    config = load_world_config("configs/world/tiny.yaml")
    return dataclasses.replace(
        config,
        name="micro",
        categories=("bathroom",),
        splits=dataclasses.replace(config.splits, val=0),
        layout=dataclasses.replace(config.layout, room_scale=0.6),
        detector=dataclasses.replace(config.detector, weights=str(untrained_weights)),
    )
