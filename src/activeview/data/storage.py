"""On-disk layout of an interactive dataset: one HDF5 file per floor plan plus a JSON manifest.

    <dir>/manifest.json                      schema version, world config + hash, detector checksum,
                                             expected plans, per-file sha256 and sizes
    <dir>/plans/<category>/<split>-<i>.h5    everything about one floor plan (see PlanRecord)

A plan file is written as ``*.h5.partial`` and renamed when complete, so a reader never mistakes
an interrupted write for a finished plan, and a resumed build redoes only what is missing.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from activeview.utils.errors import UserError, describe_os_error

SCHEMA_VERSION = 1
MANIFEST = "manifest.json"
PARTIAL_SUFFIX = ".partial"
IMAGE_CHUNK = 32  # views per compressed chunk: small enough for fast random reads


class DatasetError(UserError):
    """A missing, incomplete, corrupt or mismatched dataset; the message names the fix."""


@dataclass(frozen=True)
class PlanRecord:
    """Everything stored about one floor plan. P poses, S target slots, K objects, D detections."""

    pose_cell: np.ndarray  # (P, 2) int16
    pose_heading: np.ndarray  # (P,) int8
    pose_xy: np.ndarray  # (P, 2) float32
    next_pose: np.ndarray  # (P, 7) int32, plan-local
    free: np.ndarray  # (rows, cols) bool, reachable cells
    object_kind: np.ndarray  # (K,) str
    object_label: np.ndarray  # (K,) int16, -1 for furniture; targets come first
    object_lo: np.ndarray  # (K, 3) float32
    object_hi: np.ndarray  # (K, 3) float32
    object_blocks: np.ndarray  # (K,) bool
    rgb: np.ndarray  # (P, H, W, 3) uint8
    depth: np.ndarray  # (P, H, W) float16 metres
    gt_box: np.ndarray  # (P, S, 4) float32
    visible_pixels: np.ndarray  # (P, S) int32
    visible_fraction: np.ndarray  # (P, S) float32
    det_boxes: np.ndarray  # (P, D, 4) float32
    det_labels: np.ndarray  # (P, D) int16
    det_scores: np.ndarray  # (P, D) float32
    reward: np.ndarray  # (P, S) float32
    target_box: np.ndarray  # (P, S, 4) float32
    matched_detections: np.ndarray  # (P, S) int16
    class_detections: np.ndarray  # (P, C) int16
    episode_pose: np.ndarray  # (E,) int32, plan-local
    episode_slot: np.ndarray  # (E,) int16

    @property
    def n_targets(self) -> int:
        return int((self.object_label >= 0).sum())


IMAGE_FIELDS = ("rgb", "depth")
RECORD_FIELDS = tuple(f.name for f in fields(PlanRecord))


def plan_path(root: Path, name: str) -> Path:
    """``bathroom/train-003`` -> ``<root>/plans/bathroom/train-003.h5``."""
    return root / "plans" / f"{name}.h5"


def write_plan(path: Path, record: PlanRecord, attrs: dict[str, Any]) -> None:
    """Write a plan file atomically: readers see either nothing or the whole file.

    A failed write (a full disk, say) removes its ``.partial`` file and raises a DatasetError.
    """
    partial = path.with_name(path.name + PARTIAL_SUFFIX)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        _write_h5(partial, record, attrs)
        os.replace(partial, path)
    except BaseException as error:
        partial.unlink(missing_ok=True)
        if isinstance(error, OSError):
            raise _write_error(path, error) from None
        raise


def _write_h5(path: Path, record: PlanRecord, attrs: dict[str, Any]) -> None:
    with h5py.File(path, "w") as f:
        for key, value in attrs.items():
            f.attrs[key] = value
        for name in RECORD_FIELDS:
            value = getattr(record, name)
            if value.dtype.kind == "U":
                f.create_dataset(name, data=value.astype("S"))
            elif name in IMAGE_FIELDS:
                chunk = (min(IMAGE_CHUNK, max(len(value), 1)), *value.shape[1:])
                f.create_dataset(
                    name,
                    data=value,
                    chunks=chunk,
                    compression="gzip",
                    compression_opts=4,
                    shuffle=True,
                )
            else:
                f.create_dataset(name, data=value, compression="gzip" if value.size > 64 else None)


def _write_error(path: Path, error: OSError) -> DatasetError:
    return DatasetError(
        f"cannot write {describe_os_error(error, path)}; nothing half-written was kept, "
        "rerun `activeview dataset build` to resume"
    )


def read_plan_attrs(path: Path) -> dict[str, Any]:
    try:
        with h5py.File(path, "r") as f:
            return {key: _plain(value) for key, value in f.attrs.items()}
    except OSError as error:
        raise DatasetError(
            f"{path} is corrupt or truncated ({first_line(error)}): delete it and rerun "
            "`activeview dataset build` to rebuild that floor plan"
        ) from None


def read_plan(path: Path, images: bool = True) -> PlanRecord:
    """Read a whole plan file into memory (images optional: they are most of its size)."""
    names = RECORD_FIELDS if images else tuple(n for n in RECORD_FIELDS if n not in IMAGE_FIELDS)
    try:
        with h5py.File(path, "r") as f:
            values = {name: f[name][()] for name in names}
    except (OSError, KeyError, ValueError) as error:
        raise DatasetError(
            f"{path} is corrupt or truncated ({first_line(error)}): run `activeview dataset "
            "verify`, delete the file and rerun `activeview dataset build`"
        ) from None
    values["object_kind"] = values["object_kind"].astype("U")
    for name in IMAGE_FIELDS:
        values.setdefault(name, np.zeros((0,), np.uint8))
    return PlanRecord(**values)


def first_line(error: BaseException) -> str:
    """HDF5 errors span lines; a one-line message keeps the first."""
    return (str(error).splitlines() or [type(error).__name__])[0]


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def write_manifest(root: Path, manifest: dict[str, Any]) -> None:
    partial = root / (MANIFEST + PARTIAL_SUFFIX)
    try:
        partial.write_text(json.dumps(manifest, indent=2, sort_keys=True))
        os.replace(partial, root / MANIFEST)
    except OSError as error:
        partial.unlink(missing_ok=True)
        raise _write_error(root / MANIFEST, error) from None


def read_manifest(root: Path) -> dict[str, Any]:
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(
            f"dataset directory {root} does not exist: build it with "
            f"`activeview dataset build --world configs/world/<name>.yaml --out {root}`"
        )
    path = root / MANIFEST
    if not path.is_file():
        raise DatasetError(
            f"{path} is missing: the build of {root} has not finished; rerun "
            f"`activeview dataset build --world <config> --out {root}` to resume it"
        )
    try:
        manifest = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise DatasetError(
            f"{path} is corrupt ({first_line(error)}): delete it and rerun "
            "`activeview dataset build` with the same --out to rewrite it"
        ) from None
    version = manifest.get("schema_version")
    if version != SCHEMA_VERSION:
        raise DatasetError(
            f"{root} has dataset schema version {version}, this activeview reads "
            f"version {SCHEMA_VERSION}: rebuild it with `activeview dataset build` into a "
            "fresh --out directory"
        )
    return manifest
