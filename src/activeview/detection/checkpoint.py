"""Saving and loading CenterNet weights, and the built-in weights that ship inside the package.

A weights file ``NAME.pt`` is a torch dict (config, class names, float16 state dict) with a card
``NAME.json`` beside it recording the file's sha256, how it was trained and its held-out mAP. The
sha256 is the detector's checksum, which dataset manifests record.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import torch

from activeview.detection.centernet import CenterNet, CenterNetConfig, CenterNetDetector
from activeview.utils.errors import UserError
from activeview.utils.hashing import file_sha256
from activeview.world.config import DetectorConfig

BUILTIN_WEIGHTS = Path(__file__).parent / "weights" / "centernet.pt"
FIT_COMMAND = "activeview detector fit --world configs/world/default.yaml --out {path}"


class DetectorWeightsError(UserError):
    """Weights that are missing, corrupt or do not match their card."""


def card_path(weights: Path) -> Path:
    return Path(weights).with_suffix(".json")


def save_detector(
    model: CenterNet, class_names: tuple[str, ...], path: Path, card: dict[str, Any]
) -> str:
    """Write ``path`` (float16 weights) and its card with ``card`` plus the sha256; return it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {
        name: tensor.half() if tensor.is_floating_point() else tensor
        for name, tensor in model.state_dict().items()
    }
    payload = {"config": asdict(model.config), "class_names": list(class_names), "state": state}
    torch.save(payload, path)
    checksum = file_sha256(path)
    full_card = {"file": path.name, "sha256": checksum, "class_names": list(class_names), **card}
    card_path(path).write_text(json.dumps(full_card, indent=2) + "\n")
    return checksum


def read_card(weights: Path) -> dict[str, Any]:
    path = card_path(weights)
    if not path.is_file():
        raise DetectorWeightsError(f"{path} is missing: {_fix(weights)}")
    return json.loads(path.read_text())


def load_detector(
    path: Path, device: torch.device | str = "cpu", **detector_options: Any
) -> CenterNetDetector:
    """A frozen detector from a weights file, checked against the sha256 of its card.

    ``detector_options`` go to ``CenterNetDetector`` (max_detections, score_threshold, batch_size).
    """
    path = Path(path)
    if not path.is_file():
        raise DetectorWeightsError(f"detector weights {path} are missing: {_fix(path)}")
    checksum, expected = file_sha256(path), read_card(path)["sha256"]
    if checksum != expected:
        raise DetectorWeightsError(
            f"detector weights {path} have sha256 {checksum[:12]}..., their card says "
            f"{expected[:12]}... (corrupt or replaced): {_fix(path)}"
        )
    payload = torch.load(path, map_location="cpu", weights_only=True)
    config = CenterNetConfig(**{**payload["config"], "widths": tuple(payload["config"]["widths"])})
    model = CenterNet(config)
    state = {
        name: tensor.float() if tensor.is_floating_point() else tensor
        for name, tensor in payload["state"].items()
    }
    model.load_state_dict(state)
    class_names = tuple(payload["class_names"])
    return CenterNetDetector(model, class_names, checksum, device=device, **detector_options)


def load_builtin_detector(
    device: torch.device | str = "cpu", **detector_options: Any
) -> CenterNetDetector:
    """The detector shipped with the package, trained on the default world's training plans."""
    return load_detector(BUILTIN_WEIGHTS, device=device, **detector_options)


def detector_from_config(
    config: DetectorConfig, device: torch.device | str = "cpu"
) -> CenterNetDetector:
    """The detector a world config names: ``weights`` is "builtin" or a weights file."""
    options = {
        "max_detections": config.max_detections,
        "score_threshold": config.score_threshold,
        "batch_size": config.batch_size,
    }
    weights = BUILTIN_WEIGHTS if config.weights == "builtin" else Path(config.weights)
    return load_detector(weights, device=device, **options)


def _fix(path: Path) -> str:
    return f"retrain with `{FIT_COMMAND.format(path=path)}`"
