"""Frozen encoders' features of every view of a dataset, computed once and stored beside it.

    <dir>/features/<encoder>.npy    (P, F) float16, one row per pose, plans in manifest order
    <dir>/features/<encoder>.json   world hash, encoder checksum, shape, dtype, plans and their
                                    pose counts, the .npy's sha256

A cache is keyed by (world hash, encoder checksum): one of another world or encoder is stale and
rebuilt; one whose file does not match its record is corrupt and refused in one line. Training,
rollouts and evaluation then read an (F,) feature per view instead of its pixels.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from activeview.data.storage import DatasetError, first_line, plan_path, read_manifest
from activeview.detection.centernet import CenterNetConfig, images_to_tensor
from activeview.detection.checkpoint import load_builtin_detector
from activeview.utils.errors import describe_os_error
from activeview.utils.hashing import file_sha256

if TYPE_CHECKING:
    from activeview.data.bank import SceneBank

logger = logging.getLogger(__name__)

FEATURES_DIR = "features"
FEATURE_DTYPE = np.dtype(np.float16)
FEATURE_VERSION = 1  # bump when an encoder's output changes for the same weights
GRID = 4  # the detector's maps are pooled to GRID x GRID cells: where things are in the view
DEPTH_GRID = 8
DEPTH_RANGE = 10.0  # metres: depth is clipped to it and scaled to [0, 1]
CHUNK = 256  # views per forward pass


@dataclass(frozen=True)
class FeatureEncoder:
    """A frozen encoder of one view modality: ``encode`` maps a chunk of views to (N, width)."""

    name: str
    modality: str  # "rgb" (N, H, W, 3) uint8 or "depth" (N, H, W) float16 metres
    width: int
    checksum: str
    encode: Callable[[np.ndarray], np.ndarray]


def _digest(*parts: object) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()


def detector_width(config: CenterNetConfig) -> int:
    return (config.neck_width + config.n_classes) * GRID * GRID


def _detector() -> FeatureEncoder:
    """The shipped detector's stride-4 neck (average-pooled) and class heatmaps (max-pooled)."""
    detector = load_builtin_detector()
    model = detector.model

    @torch.inference_mode()
    def encode(views: np.ndarray) -> np.ndarray:
        neck = model.neck(images_to_tensor(views))
        heat = torch.sigmoid(model.heatmap(neck))
        parts = (F.adaptive_avg_pool2d(neck, GRID), F.adaptive_max_pool2d(heat, GRID))
        return torch.cat([part.flatten(1) for part in parts], dim=1).numpy()

    checksum = _digest("detector", FEATURE_VERSION, GRID, detector.checksum)
    return FeatureEncoder("detector", "rgb", detector_width(model.config), checksum, encode)


def _depth_grid() -> FeatureEncoder:
    """Depth on a DEPTH_GRID x DEPTH_GRID grid: each cell's mean and nearest reading."""

    @torch.inference_mode()
    def encode(views: np.ndarray) -> np.ndarray:
        depth = torch.from_numpy(views).float().clamp_(0.0, DEPTH_RANGE)[:, None] / DEPTH_RANGE
        mean = F.adaptive_avg_pool2d(depth, DEPTH_GRID)
        nearest = -F.adaptive_max_pool2d(-depth, DEPTH_GRID)
        return torch.cat([mean.flatten(1), nearest.flatten(1)], dim=1).numpy()

    checksum = _digest("depth-grid", FEATURE_VERSION, DEPTH_GRID, DEPTH_RANGE)
    return FeatureEncoder("depth-grid", "depth", 2 * DEPTH_GRID**2, checksum, encode)


FEATURE_ENCODERS: dict[str, Callable[[], FeatureEncoder]] = {
    "detector": _detector,
    "depth-grid": _depth_grid,
}
# What each encoder reads and how wide its feature is, known without loading it.
FEATURE_MODALITY = {"detector": "rgb", "depth-grid": "depth"}
FEATURE_WIDTH = {
    "detector": detector_width(CenterNetConfig()),
    "depth-grid": 2 * DEPTH_GRID**2,
}


CACHED = "cached:"  # an observation key "cached:<encoder>" holds that encoder's features


def cached_name(key: str) -> str | None:
    """The encoder of a ``cached:<encoder>`` observation key, ``None`` for other keys."""
    return key.removeprefix(CACHED) if key.startswith(CACHED) else None


def attached_features(bank: SceneBank, name: str) -> np.ndarray:
    """The features of encoder ``name`` attached to ``bank``, or a one-line error."""
    if name not in bank.features:
        raise DatasetError(
            f"this scene bank has no {name} features attached: load it with "
            f"load_bank(..., features=[{name!r}])"
        )
    return bank.features[name]


def check_encoder_name(name: str) -> None:
    if name not in FEATURE_ENCODERS:
        raise DatasetError(
            f"unknown feature encoder {name!r}: expected one of {', '.join(FEATURE_ENCODERS)}"
        )


@dataclass(frozen=True)
class FeatureCache:
    """One encoder's features of a dataset: rows of plan ``plans[i]`` are
    ``offsets[i]:offsets[i + 1]``."""

    features: np.ndarray  # (P, F) float16
    plans: tuple[str, ...]
    offsets: np.ndarray  # (n_plans + 1,) int64

    def rows(self, names: Sequence[str]) -> np.ndarray:
        """The features of plans ``names``, concatenated in that order (a bank's pose order)."""
        index = {name: i for i, name in enumerate(self.plans)}
        parts = [self.features[self.offsets[index[n]] : self.offsets[index[n] + 1]] for n in names]
        return np.concatenate(parts)


def feature_paths(root: Path, name: str) -> tuple[Path, Path]:
    """(the .npy, the .json record) of encoder ``name``'s features of dataset ``root``."""
    folder = Path(root) / FEATURES_DIR
    return folder / f"{name}.npy", folder / f"{name}.json"


def _rebuild_hint(root: Path, name: str) -> str:
    command = f"activeview dataset features --dataset {root} --encoder {name} --force"
    return f"rebuild it with `{command}`"


def read_record(root: Path, name: str) -> dict | None:
    """The JSON record of a cache, ``None`` when there is none."""
    _, record_path = feature_paths(root, name)
    if not record_path.is_file():
        return None
    try:
        return json.loads(record_path.read_text())
    except (OSError, ValueError) as error:
        raise DatasetError(
            f"{record_path} is unreadable ({first_line(error)}): {_rebuild_hint(root, name)}"
        ) from None


def is_stale(record: dict | None, world_hash: str, checksum: str) -> bool:
    """Whether a cache record is missing or was built for another world or encoder."""
    return (
        record is None
        or record.get("world_hash") != world_hash
        or record.get("encoder_checksum") != checksum
    )


def build_features(root: str | Path, name: str, progress: bool = True) -> Path:
    """Encode every view of dataset ``root`` with encoder ``name``; returns the .npy path.

    Plan by plan (one plan's views in memory at a time); the .npy and then its record are
    written to temporary files and renamed, so an interrupted build leaves no cache behind.
    """
    root = Path(root)
    check_encoder_name(name)
    manifest = read_manifest(root)
    if not manifest["complete"]:
        raise DatasetError(
            f"{root} is incomplete: finish `activeview dataset build` before computing features"
        )
    encoder = FEATURE_ENCODERS[name]()
    plans = list(manifest["plans"])
    counts = [_pose_count(root, plan) for plan in plans]
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    features = np.empty((int(offsets[-1]), encoder.width), FEATURE_DTYPE)
    bar = tqdm(total=len(features), desc=f"{name} features", unit="view", disable=not progress)
    for plan, start, stop in zip(plans, offsets[:-1], offsets[1:], strict=True):
        with h5py.File(plan_path(root, plan), "r") as f:
            views = f[encoder.modality]
            for first in range(0, stop - start, CHUNK):
                chunk = views[first : min(first + CHUNK, stop - start)]
                features[start + first : start + first + len(chunk)] = encoder.encode(chunk)
                bar.update(len(chunk))
    bar.close()
    array_path, record_path = feature_paths(root, name)
    try:
        array_path.parent.mkdir(exist_ok=True)
        partial = array_path.with_suffix(".npy.partial")
        with partial.open("wb") as f:
            np.save(f, features)
        os.replace(partial, array_path)
        record = {
            "encoder": name,
            "version": FEATURE_VERSION,
            "world_hash": manifest["world_hash"],
            "encoder_checksum": encoder.checksum,
            "shape": list(features.shape),
            "dtype": FEATURE_DTYPE.name,
            "plans": plans,
            "pose_counts": [int(c) for c in counts],
            "sha256": file_sha256(array_path),
        }
        partial = record_path.with_suffix(".json.partial")
        partial.write_text(json.dumps(record, indent=1))
        os.replace(partial, record_path)
    except OSError as error:
        raise DatasetError(
            f"cannot write features to {array_path.parent}: {describe_os_error(error)}"
        ) from None
    logger.info("%s: %s features of %d views written to %s", root, name, len(features), array_path)
    return array_path


def _pose_count(root: Path, plan: str) -> int:
    path = plan_path(root, plan)
    try:
        with h5py.File(path, "r") as f:
            return int(f["pose_heading"].shape[0])
    except (OSError, KeyError) as error:
        raise DatasetError(
            f"{path} is corrupt or truncated ({first_line(error)}): run `activeview dataset "
            "verify`, delete it and rerun `activeview dataset build`"
        ) from None


def ensure_features(
    root: str | Path, name: str, force: bool = False, progress: bool = True
) -> bool:
    """Build encoder ``name``'s features of ``root`` when missing, stale or ``force``d.

    Returns whether they were (re)built.
    """
    root = Path(root)
    check_encoder_name(name)
    world_hash = read_manifest(root)["world_hash"]
    record = read_record(root, name)
    array_path, _ = feature_paths(root, name)
    checksum = None if record is None else _expected_checksum(name, record)
    stale = is_stale(record, world_hash, checksum) or not array_path.is_file()
    if not (force or stale):
        return False
    reason = "forced" if force else "missing" if record is None else "stale"
    logger.info("%s: computing %s features (%s cache)", root, name, reason)
    build_features(root, name, progress)
    return True


def _expected_checksum(name: str, record: dict) -> str | None:
    """The current encoder's checksum; only built when the record might still be valid."""
    return FEATURE_ENCODERS[name]().checksum if record.get("encoder") == name else None


def load_features(root: str | Path, name: str, build: bool = True) -> FeatureCache:
    """Encoder ``name``'s verified features of dataset ``root``, built first when ``build``
    and they are missing or stale (a log line says so); a corrupt cache is refused."""
    root = Path(root)
    if build:
        ensure_features(root, name)
    record = read_record(root, name)
    array_path, _ = feature_paths(root, name)
    manifest = read_manifest(root)
    if is_stale(record, manifest["world_hash"], FEATURE_ENCODERS[name]().checksum):
        raise DatasetError(
            f"{root} has no up-to-date {name} features: compute them with "
            f"`activeview dataset features --dataset {root} --encoder {name}`"
        )
    try:
        features = np.load(array_path, allow_pickle=False)
    except (OSError, ValueError) as error:
        raise DatasetError(
            f"{array_path} is corrupt ({first_line(error)}): {_rebuild_hint(root, name)}"
        ) from None
    counts = np.asarray(record["pose_counts"], dtype=np.int64)
    expected = (int(counts.sum()), FEATURE_WIDTH[name])
    if (
        features.shape != expected
        or features.dtype != FEATURE_DTYPE
        or list(features.shape) != record["shape"]
        or file_sha256(array_path) != record["sha256"]
    ):
        raise DatasetError(
            f"{array_path} does not match its record ({features.dtype} {features.shape}, "
            f"expected {FEATURE_DTYPE.name} {expected}, sha256 checked): "
            f"{_rebuild_hint(root, name)}"
        )
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return FeatureCache(features, tuple(record["plans"]), offsets)


def attach_features(bank: SceneBank, root: str | Path, names: Sequence[str]) -> SceneBank:
    """``bank`` (loaded from ``root``) with the features of encoders ``names`` of its poses."""
    features = dict(bank.features)
    for name in names:
        if name not in features:
            features[name] = load_features(root, name).rows(bank.plan_names)
    return replace(bank, features=features)


def bank_features(bank: SceneBank, name: str) -> np.ndarray:
    """The (P, F) features of encoder ``name`` of ``bank``'s poses, loaded from the dataset
    the bank was read from when not attached to it."""
    if name in bank.features:
        return bank.features[name]
    if bank.root is None:
        raise DatasetError(
            f"this scene bank has no {name} features and no dataset to read them from: load it "
            f"with load_bank(..., features=[{name!r}])"
        )
    return load_features(bank.root, name).rows(bank.plan_names)
