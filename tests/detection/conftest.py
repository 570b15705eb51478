"""Synthetic detection data: solid rectangles whose colour is their class, on noise backgrounds."""

from __future__ import annotations

import numpy as np
import pytest

from activeview.detection.training import DetectionSamples

CLASS_COLOURS = np.array([[230, 40, 40], [40, 200, 60], [50, 80, 230]], np.uint8)


def make_rectangles(
    n_images: int, seed: int, size: int = 48, max_objects: int = 3
) -> DetectionSamples:
    """Up to ``max_objects`` non-overlapping-ish rectangles per image, one class per colour."""
    rng = np.random.default_rng(seed)
    images = rng.integers(0, 120, (n_images, size, size, 3), dtype=np.uint8)
    boxes = np.zeros((n_images, max_objects, 4), np.float32)
    labels = np.full((n_images, max_objects), -1, np.int16)
    for i in range(n_images):
        for k in range(rng.integers(1, max_objects + 1)):
            w, h = rng.integers(size // 6, size // 2, 2)
            x0, y0 = rng.integers(0, size - w), rng.integers(0, size - h)
            label = rng.integers(len(CLASS_COLOURS))
            images[i, y0 : y0 + h, x0 : x0 + w] = CLASS_COLOURS[label]
            boxes[i, k] = np.array([x0, y0, x0 + w, y0 + h]) / size
            labels[i, k] = label
    return DetectionSamples(images, boxes, labels)


@pytest.fixture(scope="session")
def rectangles() -> DetectionSamples:
    return make_rectangles(384, seed=0)


@pytest.fixture(scope="session")
def held_out_rectangles() -> DetectionSamples:
    return make_rectangles(64, seed=1)
