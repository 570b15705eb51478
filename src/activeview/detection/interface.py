"""The one interface every detector implements: an RGB image batch in, padded detections out.

A detector is anything with ``class_names``, ``checksum`` and ``detect``; the built-in CenterNet,
a torchvision COCO model or a DETR with local weights all plug in behind it (see ``adapters``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class Detections:
    """Detections of a batch of N images, padded to D per image and sorted by descending score.

    Boxes are normalised ``(x0, y0, x1, y1)`` in ``[0, 1]`` image coordinates. Padding entries
    have label -1, score 0 and an all-zero box.
    """

    boxes: np.ndarray  # (N, D, 4) float32
    labels: np.ndarray  # (N, D) int16
    scores: np.ndarray  # (N, D) float32

    def __len__(self) -> int:
        return int(self.labels.shape[0])

    @property
    def max_detections(self) -> int:
        return int(self.labels.shape[1])

    @property
    def valid(self) -> np.ndarray:
        """(N, D) bool: which entries are real detections rather than padding."""
        return self.labels >= 0

    @classmethod
    def empty(cls, n_images: int, max_detections: int) -> Detections:
        return cls(
            boxes=np.zeros((n_images, max_detections, 4), np.float32),
            labels=np.full((n_images, max_detections), -1, np.int16),
            scores=np.zeros((n_images, max_detections), np.float32),
        )

    @classmethod
    def concatenate(cls, parts: Sequence[Detections]) -> Detections:
        """Stack batches along N, padding every part to the widest D."""
        width = max((part.max_detections for part in parts), default=0)
        padded = [part.pad_to(width) for part in parts]
        return cls(
            boxes=np.concatenate([part.boxes for part in padded]),
            labels=np.concatenate([part.labels for part in padded]),
            scores=np.concatenate([part.scores for part in padded]),
        )

    def pad_to(self, max_detections: int) -> Detections:
        """The same detections with room for ``max_detections`` per image (never truncates)."""
        extra = max_detections - self.max_detections
        if extra < 0:
            raise ValueError(f"cannot pad {self.max_detections} detections to {max_detections}")
        if extra == 0:
            return self
        return Detections(
            boxes=np.pad(self.boxes, ((0, 0), (0, extra), (0, 0))),
            labels=np.pad(self.labels, ((0, 0), (0, extra)), constant_values=-1),
            scores=np.pad(self.scores, ((0, 0), (0, extra))),
        )


@runtime_checkable
class Detector(Protocol):
    """A frozen object detector over ``class_names`` (a label indexes this tuple)."""

    class_names: tuple[str, ...]
    checksum: str  # identifies the weights; dataset manifests record it

    def detect(self, images: np.ndarray) -> Detections:
        """Detect objects in ``(N, H, W, 3) uint8`` RGB images."""
        ...


def pack_detections(
    per_image: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]], max_detections: int
) -> Detections:
    """Pad ragged per-image ``(boxes (K, 4), labels (K,), scores (K,))`` into ``Detections``.

    Entries are sorted by descending score and the best ``max_detections`` kept, so adapters for
    detectors that return variable-length lists (torchvision, DETR) share one code path.
    """
    packed = Detections.empty(len(per_image), max_detections)
    for row, (boxes, labels, scores) in enumerate(per_image):
        order = np.argsort(-np.asarray(scores), kind="stable")[:max_detections]
        k = len(order)
        packed.boxes[row, :k] = np.asarray(boxes, np.float32)[order]
        packed.labels[row, :k] = np.asarray(labels)[order]
        packed.scores[row, :k] = np.asarray(scores, np.float32)[order]
    return packed
