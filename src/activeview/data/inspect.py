"""``dataset verify`` and ``dataset info``: integrity problems by name, and counts per category."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import h5py
import numpy as np

from activeview.data.storage import (
    PARTIAL_SUFFIX,
    DatasetError,
    plan_path,
    read_manifest,
    read_plan,
)
from activeview.utils.hashing import file_sha256


def verify_dataset(root: str | Path) -> list[str]:
    """Every integrity problem of a dataset, one line each (an empty list means it is whole)."""
    root = Path(root)
    try:
        manifest = read_manifest(root)
    except DatasetError as error:
        return [str(error)]
    problems = [
        f"{name}: missing (the build was interrupted; rerun dataset build to finish)"
        for name in manifest["missing"]
    ]
    for name, entry in manifest["plans"].items():
        path = plan_path(root, name)
        if not path.is_file():
            problems.append(f"{name}: file {path} is missing; rerun dataset build to rebuild it")
            continue
        if file_sha256(path) != entry["sha256"]:
            problems.append(
                f"{name}: checksum of {path} does not match the manifest (corrupt or "
                "modified); delete it and rerun dataset build"
            )
            continue
        problems += [f"{name}: {p}" for p in _check_plan(path, manifest)]
    for partial in sorted((root / "plans").rglob(f"*{PARTIAL_SUFFIX}")):
        problems.append(
            f"{partial}: interrupted write (ignored by readers; the next dataset build redoes it)"
        )
    return problems


def _check_plan(path: Path, manifest: dict) -> list[str]:
    try:
        with h5py.File(path, "r") as f:
            attrs = dict(f.attrs)
            image_shapes = {name: f[name].shape for name in ("rgb", "depth")}
        record = read_plan(path, images=False)
    except (OSError, KeyError, DatasetError) as error:
        return [f"unreadable ({error})"]
    problems = []
    for key in ("world_hash", "detector_checksum"):
        if attrs.get(key) != manifest[key]:
            problems.append(f"{key} {attrs.get(key)} differs from the manifest's {manifest[key]}")
    n = len(record.pose_heading)
    for name, shape in image_shapes.items():
        if shape[0] != n:
            problems.append(f"{name} holds {shape[0]} views for {n} poses")
    if record.next_pose.min() < 0 or record.next_pose.max() >= n:
        problems.append("transition table points outside the plan's poses")
    n_targets = record.n_targets
    if len(record.episode_pose) and (
        record.episode_pose.max() >= n or record.episode_slot.max() >= n_targets
    ):
        problems.append("an initial episode points at a pose or target that does not exist")
    if record.reward.shape != (n, n_targets) or not np.isfinite(record.reward).all():
        problems.append(f"reward table has shape {record.reward.shape} or non-finite values")
    return problems


def dataset_info(root: str | Path) -> dict:
    """Counts per category and split (plans, poses, targets, initial episodes, bytes)."""
    root = Path(root)
    manifest = read_manifest(root)
    table: dict = defaultdict(
        lambda: defaultdict(
            lambda: dict.fromkeys(("plans", "poses", "targets", "episodes", "bytes"), 0)
        )
    )
    for name, entry in manifest["plans"].items():
        category, rest = name.split("/")
        split = rest.rsplit("-", 1)[0]
        with h5py.File(plan_path(root, name), "r") as f:
            row = table[category][split]
            row["plans"] += 1
            row["poses"] += int(f["pose_heading"].shape[0])
            row["targets"] += int((f["object_label"][()] >= 0).sum())
            row["episodes"] += int(f["episode_pose"].shape[0])
            row["bytes"] += int(entry["bytes"])
    world = manifest["world"]
    return {
        "path": str(root),
        "world": world["name"],
        "world_hash": manifest["world_hash"],
        "detector_checksum": manifest["detector_checksum"],
        "complete": manifest["complete"],
        "missing": len(manifest["missing"]),
        "resolution": world["camera"]["resolution"],
        "categories": {c: dict(splits) for c, splits in table.items()},
    }
