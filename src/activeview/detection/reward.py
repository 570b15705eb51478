"""The paper's reward delta and per-pose detection statistics, vectorised over poses and targets.

The reward of a view for a target object is the confidence of the detector's best detection of the
target's class whose IoU with the target's ground-truth box is at least 0.5, and 0 without one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from activeview.detection.interface import Detections

IOU_THRESHOLD = 0.5
# Detections at least this confident are counted in `matched` and `class_counts`.
CONFIDENT_SCORE = 0.5


@dataclass(frozen=True)
class RewardTable:
    """Per-view outcomes for P views, S target slots and C classes."""

    reward: np.ndarray  # (P, S) float32, the paper's delta
    target_box: np.ndarray  # (P, S, 4) float32, the rewarded detection's box, zeros when none
    matched: np.ndarray  # (P, S) int16, confident same-class detections at IoU >= 0.5
    class_counts: np.ndarray  # (P, C) int16, confident detections per class


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of xyxy boxes ``a (..., 4)`` and ``b (..., 4)``, broadcast over the leading axes.

    Pairwise IoU of two sets is ``box_iou(a[:, None], b[None])``. Degenerate boxes give 0.
    """
    lo = np.maximum(a[..., :2], b[..., :2])
    hi = np.minimum(a[..., 2:], b[..., 2:])
    inter = np.prod(np.clip(hi - lo, 0.0, None), axis=-1)
    area_a = np.prod(np.clip(a[..., 2:] - a[..., :2], 0.0, None), axis=-1)
    area_b = np.prod(np.clip(b[..., 2:] - b[..., :2], 0.0, None), axis=-1)
    union = area_a + area_b - inter
    return np.divide(inter, union, out=np.zeros_like(inter, dtype=np.float32), where=union > 0)


def reward_table(
    detections: Detections,
    gt_boxes: np.ndarray,
    gt_classes: np.ndarray,
    n_classes: int,
    iou_threshold: float = IOU_THRESHOLD,
    confident_score: float = CONFIDENT_SCORE,
) -> RewardTable:
    """Score every target slot of every view against that view's detections.

    ``gt_boxes (P, S, 4)`` are normalised xyxy boxes of the targets' visible pixels, all zeros
    when a target is not visible; ``gt_classes`` is ``(S,)`` or ``(P, S)`` with -1 for empty slots.
    Memory grows as P * S * D, so callers chunk very large P.
    """
    n_views, n_slots = gt_boxes.shape[:2]
    classes = np.broadcast_to(gt_classes, (n_views, n_slots))
    present = (classes >= 0) & gt_boxes.any(axis=-1)  # (P, S)

    iou = box_iou(detections.boxes[:, None, :, :], gt_boxes[:, :, None, :])  # (P, S, D)
    same_class = detections.labels[:, None, :] == classes[:, :, None]
    hit = same_class & (iou >= iou_threshold) & present[:, :, None]

    hit_scores = np.where(hit, detections.scores[:, None, :], 0.0).astype(np.float32)
    best = hit_scores.argmax(axis=-1)  # (P, S)
    reward = np.take_along_axis(hit_scores, best[..., None], axis=-1)[..., 0]
    best_box = np.take_along_axis(detections.boxes, best[..., None], axis=1)  # (P, S, 4)
    target_box = np.where((reward > 0)[..., None], best_box, 0.0).astype(np.float32)

    confident = detections.scores >= confident_score  # (P, D)
    matched = (hit & confident[:, None, :]).sum(axis=-1).astype(np.int16)
    one_hot = detections.labels[..., None] == np.arange(n_classes)  # (P, D, C); padding is -1
    class_counts = (one_hot & confident[..., None]).sum(axis=1).astype(np.int16)
    return RewardTable(reward, target_box, matched, class_counts)
