"""Ground truth from instance masks: each target's visible box, pixel count and visible fraction."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Annotations:
    gt_box: np.ndarray  # (N, S, 4) float32 normalised xyxy of the visible pixels, zeros if none
    visible_pixels: np.ndarray  # (N, S) int32
    visible_fraction: np.ndarray  # (N, S) float32: visible / unoccluded in-view pixels


def annotate(instance: np.ndarray, unoccluded: np.ndarray) -> Annotations:
    """Annotate views ``instance (N, H, W)`` for target slots 0..S-1 (instance ids 1..S)."""
    n, height, width = instance.shape
    n_slots = unoccluded.shape[1]
    ids = np.arange(1, n_slots + 1, dtype=instance.dtype)
    mask = instance[:, None] == ids[None, :, None, None]  # (N, S, H, W)
    rows, cols = mask.any(axis=3), mask.any(axis=2)  # (N, S, H), (N, S, W)
    visible = rows.any(axis=2)
    y0 = rows.argmax(axis=2)
    y1 = height - rows[..., ::-1].argmax(axis=2)
    x0 = cols.argmax(axis=2)
    x1 = width - cols[..., ::-1].argmax(axis=2)
    scale = np.array([width, height, width, height], dtype=np.float32)
    boxes = np.stack([x0, y0, x1, y1], axis=-1).astype(np.float32) / scale
    boxes[~visible] = 0.0
    pixels = mask.sum(axis=(2, 3), dtype=np.int32)
    fraction = np.divide(
        pixels, unoccluded, out=np.zeros(pixels.shape, np.float32), where=unoccluded > 0
    ).astype(np.float32)
    return Annotations(boxes, pixels, np.minimum(fraction, 1.0))
