"""Load an interactive dataset (or a subset of its categories and splits) into a SceneBank."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path

import h5py
import numpy as np
import torch
import torch.nn.functional as F

from activeview.data.bank import Episodes, SceneBank
from activeview.data.features import attach_features
from activeview.data.storage import (
    IMAGE_FIELDS,
    DatasetError,
    PlanRecord,
    first_line,
    plan_path,
    read_manifest,
    read_plan,
)
from activeview.data.validate import plan_problems
from activeview.world.catalog import CATEGORIES, OBJECT_CLASSES
from activeview.world.config import SPLITS


def _select(
    manifest: dict, categories: Sequence[str] | None, splits: Sequence[str] | None, root: Path
) -> list[str]:
    world = manifest["world"]
    built_categories = list(world["categories"])
    for category in categories or ():
        if category not in built_categories:
            known = (
                f"one of {', '.join(CATEGORIES)}"
                if category not in CATEGORIES
                else f"this dataset has {', '.join(built_categories)}"
            )
            raise DatasetError(f"unknown category {category!r} for {root}: {known}")
    for split in splits or ():
        if split not in SPLITS:
            raise DatasetError(f"unknown split {split!r}: expected one of {', '.join(SPLITS)}")
    if not manifest["complete"]:
        missing = manifest["missing"]
        raise DatasetError(
            f"{root} is incomplete ({len(missing)} floor plans missing, e.g. {missing[0]}): "
            f"rerun `activeview dataset build --world <config> --out {root}` to finish it"
        )
    wanted_c = set(categories or built_categories)
    wanted_s = set(splits or SPLITS)
    names = [
        name
        for name in manifest["plans"]
        if name.split("/")[0] in wanted_c and name.split("/")[1].rsplit("-", 1)[0] in wanted_s
    ]
    if not names:
        raise DatasetError(
            f"{root} has no floor plans for categories {sorted(wanted_c)} and "
            f"splits {sorted(wanted_s)}: check --category/--split"
        )
    return sorted(names, key=lambda n: (CATEGORIES.index(n.split("/")[0]), n))


def load_bank(
    root: str | Path,
    categories: Sequence[str] | None = None,
    splits: Sequence[str] | None = None,
    images: bool = True,
    features: Sequence[str] = (),
    view_sizes: Mapping[str, int] | None = None,
) -> SceneBank:
    """All poses of the chosen plans in RAM; ``images=False`` skips RGB and depth (fast, small).

    ``features`` names frozen encoders whose cached features are attached (computed first when
    missing or stale, see :mod:`activeview.data.features`). ``view_sizes`` (``{"rgb": 32,
    "depth": 32}``) stores those views resized once, plan by plan, as the image encoders would
    resize them every step (:func:`resize_views`); absent keys keep the rendered size.
    """
    root = Path(root)
    manifest = read_manifest(root)
    names = _select(manifest, categories, splits, root)
    records = [_read_checked(root, name, manifest["world"]) for name in names]
    bank = replace(_concatenate(names, records, manifest), root=str(root))
    if images:
        camera = manifest["world"]["camera"]
        rgb, depth = _read_images(root, names, bank.pose_offset, camera, view_sizes or {})
        bank = replace(bank, rgb=rgb, depth=depth)
    return attach_features(bank, root, features) if features else bank


def _read_checked(root: Path, name: str, world: dict) -> PlanRecord:
    """A plan's arrays (no images), refused when one holds a value it may not."""
    path = plan_path(root, name)
    record = read_plan(path, images=False)
    problems = plan_problems(
        record, name.split("/")[0], world["grid"]["n_headings"], world["camera"]["resolution"]
    )
    if problems:
        raise DatasetError(
            f"{path}: {problems[0]}, so the file is corrupt or was modified: run `activeview "
            f"dataset verify --deep {root}`, delete the file and rerun `activeview dataset build`"
        )
    return record


def _concatenate(names: list[str], records: list[PlanRecord], manifest: dict) -> SceneBank:
    counts = np.array([len(r.pose_heading) for r in records])
    offset = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    n_slots = max(r.n_targets for r in records)

    def padded(get, fill=0) -> np.ndarray:
        """Stack per-plan (P, s, ...) arrays into (P_total, n_slots, ...), padding the slots."""
        parts = []
        for r in records:
            value = get(r)
            pad = [(0, 0), (0, n_slots - value.shape[1])] + [(0, 0)] * (value.ndim - 2)
            parts.append(np.pad(value, pad, constant_values=fill))
        return np.concatenate(parts)

    def cat(get) -> np.ndarray:
        return np.concatenate([get(r) for r in records])

    object_class = np.full((len(records), n_slots), -1, dtype=np.int16)
    object_xyz = np.zeros((len(records), n_slots, 3), dtype=np.float32)
    for p, r in enumerate(records):
        s = r.n_targets
        object_class[p, :s] = r.object_label[:s]
        object_xyz[p, :s] = (r.object_lo[:s] + r.object_hi[:s]) / 2
    plan_of_pose = np.repeat(np.arange(len(records), dtype=np.int32), counts)
    episode_pose = np.concatenate(
        [r.episode_pose.astype(np.int64) + offset[p] for p, r in enumerate(records)]
    )
    world = manifest["world"]
    return SceneBank(
        plan_names=tuple(names),
        plan_category=np.array([CATEGORIES.index(n.split("/")[0]) for n in names], np.int16),
        pose_offset=offset,
        pose_plan=plan_of_pose,
        pose_cell=cat(lambda r: r.pose_cell),
        pose_heading=cat(lambda r: r.pose_heading),
        pose_xy=cat(lambda r: r.pose_xy),
        next_pose=np.concatenate(
            [r.next_pose + np.int32(offset[p]) for p, r in enumerate(records)]
        ),
        object_class=object_class,
        object_xyz=object_xyz,
        reward=padded(lambda r: r.reward),
        target_box=padded(lambda r: r.target_box),
        gt_box=padded(lambda r: r.gt_box),
        visible_pixels=padded(lambda r: r.visible_pixels),
        visible_fraction=padded(lambda r: r.visible_fraction),
        matched_detections=padded(lambda r: r.matched_detections),
        class_detections=cat(lambda r: r.class_detections).reshape(-1, len(OBJECT_CLASSES)),
        det_boxes=cat(lambda r: r.det_boxes),
        det_labels=cat(lambda r: r.det_labels),
        det_scores=cat(lambda r: r.det_scores),
        episodes=Episodes(pose=episode_pose, slot=cat(lambda r: r.episode_slot).astype(np.int16)),
        n_headings=int(world["grid"]["n_headings"]),
        cell_size=float(world["grid"]["cell_size"]),
    )


def _read_images(
    root: Path, names: list[str], offset: np.ndarray, camera: dict, sizes: Mapping[str, int]
):
    """Read every plan's views into one preallocated array per modality (no second copy of
    the whole bank), resized plan by plan to ``sizes``."""
    res = int(camera["resolution"])
    total = int(offset[-1])
    size = {field: int(sizes.get(field, res)) for field in IMAGE_FIELDS}
    arrays = {
        "rgb": np.empty((total, size["rgb"], size["rgb"], 3), np.uint8),
        "depth": np.empty((total, size["depth"], size["depth"]), np.float16),
    }
    for p, name in enumerate(names):
        path = plan_path(root, name)
        rows = np.s_[offset[p] : offset[p + 1]]
        try:
            with h5py.File(path, "r") as f:
                for field in IMAGE_FIELDS:
                    if size[field] == res:
                        f[field].read_direct(arrays[field], dest_sel=rows)
                    else:
                        arrays[field][rows] = resize_views(f[field][()], size[field])
        except (OSError, KeyError, TypeError) as error:
            raise DatasetError(
                f"{path} is corrupt or truncated ({first_line(error)}): run `activeview dataset "
                "verify`, delete it and rerun `activeview dataset build`"
            ) from None
    return arrays["rgb"], arrays["depth"]


def resize_views(views: np.ndarray, size: int) -> np.ndarray:
    """Stored views resized to ``size`` x ``size``: RGB (N,H,W,3) uint8 or depth (N,H,W)
    float16, by the image encoders' antialiased bilinear resize in float32, RGB rounded back to
    uint8."""
    channels_last = views.ndim == 4
    pixels = torch.from_numpy(views).float()
    pixels = pixels.permute(0, 3, 1, 2) if channels_last else pixels[:, None]
    resized = F.interpolate(
        pixels, size=(size, size), mode="bilinear", align_corners=False, antialias=True
    )
    if channels_last:
        return resized.permute(0, 2, 3, 1).round_().clamp_(0, 255).to(torch.uint8).numpy()
    return resized[:, 0].to(torch.float16).numpy()
