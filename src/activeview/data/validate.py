"""What each array of a plan file may hold, checked with a few vectorised comparisons per array.

A bit flipped on disk (or by a bad copy) either breaks an index (a pose, slot or class outside its
table), a box or score outside [0, 1], or the agreement between an object's label and its kind.
``plan_problems`` finds those without re-deriving anything; ``dataset verify --deep`` goes further.
"""

from __future__ import annotations

import numpy as np

from activeview.data.storage import PlanRecord
from activeview.world.catalog import CATEGORY_TARGETS, N_ACTIONS, OBJECT_CLASSES


def plan_problems(
    record: PlanRecord, category: str, n_headings: int, resolution: int
) -> list[str]:
    """One line per array holding a shape or value it may not (empty when the plan is sound)."""
    problems = _shape_problems(record)
    if problems:  # value checks index with these shapes
        return problems
    n_poses, n_slots = len(record.pose_heading), record.n_targets
    n_classes, n_detections = len(OBJECT_CLASSES), record.det_labels.shape[1]
    checks = [
        _labels_problem(record, category),
        _outside("pose_heading", record.pose_heading, 0, n_headings - 1),
        _cells_problem(record),
        _outside("pose_xy", record.pose_xy, -1e4, 1e4),
        _outside("next_pose", record.next_pose, 0, n_poses - 1),
        _outside("episode_pose", record.episode_pose, 0, n_poses - 1),
        _outside("episode_slot", record.episode_slot, 0, n_slots - 1),
        _outside("det_labels", record.det_labels, -1, n_classes - 1),
        _outside("det_scores", record.det_scores, 0.0, 1.0),
        _outside("reward", record.reward, 0.0, 1.0),
        _outside("visible_pixels", record.visible_pixels, 0, resolution * resolution),
        _outside("visible_fraction", record.visible_fraction, 0.0, 1.0),
        _outside("matched_detections", record.matched_detections, 0, n_detections),
        _outside("class_detections", record.class_detections, 0, n_detections),
        _box_problem("gt_box", record.gt_box),
        _box_problem("target_box", record.target_box),
        _box_problem("det_boxes", record.det_boxes),
    ]
    return [problem for problem in checks if problem is not None]


def _shape_problems(record: PlanRecord) -> list[str]:
    n_poses, n_objects = len(record.pose_heading), len(record.object_label)
    n_slots, n_detections = record.n_targets, record.det_labels.shape[-1]
    expected = {
        "pose_cell": (n_poses, 2),
        "pose_xy": (n_poses, 2),
        "next_pose": (n_poses, N_ACTIONS),
        "object_kind": (n_objects,),
        "object_lo": (n_objects, 3),
        "object_hi": (n_objects, 3),
        "object_blocks": (n_objects,),
        "gt_box": (n_poses, n_slots, 4),
        "visible_pixels": (n_poses, n_slots),
        "visible_fraction": (n_poses, n_slots),
        "reward": (n_poses, n_slots),
        "target_box": (n_poses, n_slots, 4),
        "matched_detections": (n_poses, n_slots),
        "class_detections": (n_poses, len(OBJECT_CLASSES)),
        "det_boxes": (n_poses, n_detections, 4),
        "det_labels": (n_poses, n_detections),
        "det_scores": (n_poses, n_detections),
        "episode_slot": record.episode_pose.shape,
    }
    problems = [
        f"{name} has shape {getattr(record, name).shape}, expected {shape}"
        for name, shape in expected.items()
        if getattr(record, name).shape != shape
    ]
    if record.free.ndim != 2:
        problems.append(f"free has shape {record.free.shape}, expected (rows, cols)")
    return problems


def _outside(name: str, values: np.ndarray, lo: float, hi: float) -> str | None:
    """The first value outside ``[lo, hi]`` (NaN included), or None."""
    bad = ~((values >= lo) & (values <= hi))
    if not bad.any():
        return None
    where = np.unravel_index(np.argmax(bad), values.shape)
    index = ", ".join(map(str, (int(i) for i in where)))
    return f"{name}[{index}] = {values[where]} is outside [{lo}, {hi}]"


def _labels_problem(record: PlanRecord, category: str) -> str | None:
    """Targets come first, each labelled with its own kind's class, a class of its category."""
    labels, n_slots = record.object_label, record.n_targets
    problem = _outside("object_label", labels, -1, len(OBJECT_CLASSES) - 1)
    if problem is not None:
        return problem
    if (labels[:n_slots] < 0).any():
        return "object_label has furniture (-1) before a target: targets come first"
    names = np.asarray(OBJECT_CLASSES)[labels[:n_slots]]
    mismatch = names != record.object_kind[:n_slots]
    if mismatch.any():
        k = int(np.argmax(mismatch))
        return (
            f"object_label[{k}] = {labels[k]} ({names[k]}) disagrees with object_kind[{k}] = "
            f"{record.object_kind[k]!r}"
        )
    foreign = ~np.isin(names, list(CATEGORY_TARGETS[category]))
    if foreign.any():
        k = int(np.argmax(foreign))
        return f"object_label[{k}] = {labels[k]} ({names[k]}) is not a {category} target"
    return None


def _cells_problem(record: PlanRecord) -> str | None:
    """Every pose stands on a reachable cell of the plan's grid."""
    rows, cols = record.free.shape
    problem = _outside("pose_cell[:, 0]", record.pose_cell[:, 0], 0, rows - 1) or _outside(
        "pose_cell[:, 1]", record.pose_cell[:, 1], 0, cols - 1
    )
    if problem is not None:
        return problem
    blocked = ~record.free[record.pose_cell[:, 0], record.pose_cell[:, 1]]
    if blocked.any():
        p = int(np.argmax(blocked))
        return f"pose_cell[{p}] = {record.pose_cell[p].tolist()} is not a free cell of free"
    return None


def _box_problem(name: str, boxes: np.ndarray) -> str | None:
    """Normalised xyxy boxes: coordinates in [0, 1] with x0 <= x1 and y0 <= y1."""
    problem = _outside(name, boxes, 0.0, 1.0)
    if problem is not None:
        return problem
    inverted = (boxes[..., 0] > boxes[..., 2]) | (boxes[..., 1] > boxes[..., 3])
    if inverted.any():
        where = np.unravel_index(np.argmax(inverted), inverted.shape)
        index = ", ".join(str(int(i)) for i in where)
        return f"{name}[{index}] = {boxes[where].tolist()} has x0 > x1 or y0 > y1"
    return None
