"""``dataset verify`` and ``dataset info``: integrity problems by name, and counts per category."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import h5py
import numpy as np

from activeview.data.build import layout_arrays, target_centres
from activeview.data.initial_episodes import initial_episodes
from activeview.data.storage import (
    IMAGE_FIELDS,
    PARTIAL_SUFFIX,
    DatasetError,
    PlanRecord,
    first_line,
    plan_path,
    read_manifest,
    read_plan,
)
from activeview.data.validate import plan_problems
from activeview.detection.interface import Detections
from activeview.detection.reward import reward_table
from activeview.utils.config import from_mapping
from activeview.utils.hashing import file_sha256
from activeview.world.catalog import OBJECT_CLASSES
from activeview.world.config import WorldConfig
from activeview.world.floorplan import generate_floorplan
from activeview.world.grid import build_pose_graph


def verify_dataset(root: str | Path, deep: bool = False) -> list[str]:
    """Every integrity problem of a dataset, one line each (an empty list means it is whole).

    Checksums, shapes and value ranges always; ``deep`` also re-derives from the world config and
    the stored detections what the build derived: poses, moves, objects, rewards and episodes.
    """
    root = Path(root)
    try:
        manifest = read_manifest(root)
    except DatasetError as error:
        return [str(error)]
    problems = [
        f"{name}: missing (the build was interrupted; rerun dataset build to finish)"
        for name in manifest["missing"]
    ]
    config = from_mapping(WorldConfig, manifest["world"], "world") if deep else None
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
        problems += [f"{name}: {p}" for p in _check_plan(path, name, manifest, config)]
    for partial in sorted((root / "plans").rglob(f"*{PARTIAL_SUFFIX}")):
        problems.append(
            f"{partial}: interrupted write (ignored by readers; the next dataset build redoes it)"
        )
    return problems


def _check_plan(path: Path, name: str, manifest: dict, config: WorldConfig | None) -> list[str]:
    try:
        with h5py.File(path, "r") as f:
            attrs = dict(f.attrs)
            image_shapes = {field: f[field].shape for field in IMAGE_FIELDS}
        record = read_plan(path, images=config is not None)
    except (OSError, KeyError, DatasetError) as error:
        return [f"unreadable ({first_line(error)})"]
    problems = [
        f"{key} {attrs.get(key)} differs from the manifest's {manifest[key]}"
        for key in ("world_hash", "detector_checksum")
        if attrs.get(key) != manifest[key]
    ]
    n = len(record.pose_heading)
    problems += [
        f"{field} holds {shape[0]} views for {n} poses"
        for field, shape in image_shapes.items()
        if shape[0] != n
    ]
    world = manifest["world"]
    problems += plan_problems(
        record, name.split("/")[0], world["grid"]["n_headings"], world["camera"]["resolution"]
    )
    if config is None or problems:  # re-deriving needs arrays of the right shapes
        return problems
    return _rederived_problems(record, config, name)


def _rederived_problems(record: PlanRecord, config: WorldConfig, name: str) -> list[str]:
    """Each stored array that differs from what the build would derive from its inputs."""
    category, rest = name.split("/")
    split, index = rest.rsplit("-", 1)
    plan = generate_floorplan(config, category, split, int(index))
    graph = build_pose_graph(plan, config.grid)
    layout = layout_arrays(plan, graph)
    n_slots = record.n_targets
    detections = Detections(record.det_boxes, record.det_labels, record.det_scores)
    rewards = reward_table(
        detections, record.gt_box, record.object_label[:n_slots], len(OBJECT_CLASSES)
    )
    episode_pose, episode_slot = initial_episodes(
        record.reward,
        record.gt_box,
        layout["pose_xy"],
        target_centres(plan),
        config.episodes,
        config.camera.resolution,
    )
    source = {key: (value, "the world config") for key, value in layout.items()}
    source |= {
        key: (value, "the stored detections and ground-truth boxes")
        for key, value in (
            ("reward", rewards.reward),
            ("target_box", rewards.target_box),
            ("matched_detections", rewards.matched),
            ("class_detections", rewards.class_counts),
        )
    }
    source |= {
        "episode_pose": (episode_pose, "the paper's episode rules"),
        "episode_slot": (episode_slot, "the paper's episode rules"),
    }
    problems = [
        problem
        for key, (expected, origin) in source.items()
        if (problem := _differs(key, getattr(record, key), expected, origin)) is not None
    ]
    seen = record.visible_pixels > 0
    if (seen != record.gt_box.any(axis=-1)).any():
        problems.append("visible_pixels and gt_box disagree on which targets are visible")
    max_depth = np.float16(config.camera.max_depth)
    if not ((record.depth >= 0) & (record.depth <= max_depth)).all():
        problems.append(f"depth holds values outside [0, {max_depth}] metres (or NaN)")
    return problems


def _differs(key: str, stored: np.ndarray, expected: np.ndarray, origin: str) -> str | None:
    if stored.shape != expected.shape:
        return f"{key} has shape {stored.shape}, {origin} give {expected.shape}"
    different = stored != expected
    if not different.any():
        return None
    where = np.unravel_index(np.argmax(different), different.shape)
    index = ", ".join(str(int(i)) for i in where)
    return (
        f"{key} differs from what {origin} give in {int(different.sum())} of {different.size} "
        f"values (first at [{index}]: stored {stored[where]}, expected {expected[where]})"
    )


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
        path = plan_path(root, name)
        try:
            with h5py.File(path, "r") as f:
                counts = {
                    "poses": int(f["pose_heading"].shape[0]),
                    "targets": int((f["object_label"][()] >= 0).sum()),
                    "episodes": int(f["episode_pose"].shape[0]),
                }
        except (OSError, KeyError) as error:
            raise DatasetError(
                f"{path} is corrupt or truncated ({first_line(error)}): run "
                f"`activeview dataset verify {root}`, delete the file and rerun "
                "`activeview dataset build`"
            ) from None
        row = table[category][split]
        row["plans"] += 1
        for key, value in counts.items():
            row[key] += value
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
