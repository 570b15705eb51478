"""Third-party detectors behind the ``Detector`` interface, e.g. for AI2-THOR images.

``TorchvisionDetector`` wraps any model with torchvision's detection API (a list of ``(3, H, W)``
float images in, a list of ``{"boxes", "labels", "scores"}`` in pixels out): Faster R-CNN,
RetinaNet, FCOS, SSD, or a DETR wrapped to that API, with locally stored weights.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import torch
from torch import Tensor

from activeview.detection.interface import Detections, pack_detections

# COCO names of the catalogue's classes where they differ (lamp, bathtub, armchair have none).
COCO_ALIASES: dict[str, str] = {
    "couch": "sofa",
    "tv": "television",
    "potted plant": "plant",
    "refrigerator": "fridge",
    "oven": "stove",
}

TorchvisionModel = Callable[[list[Tensor]], list[dict[str, Tensor]]]


def label_map(
    source_names: Sequence[str], class_names: Sequence[str], aliases: dict[str, str]
) -> np.ndarray:
    """``(len(source_names),)`` int16: our class index of each source label, -1 when none."""
    lookup = {name: index for index, name in enumerate(class_names)}
    return np.array([lookup.get(aliases.get(n, n), -1) for n in source_names], np.int16)


class TorchvisionDetector:
    """A torchvision-style detection model whose labels are mapped onto ``class_names``.

    ``source_names`` lists the model's own label names by label id (torchvision's
    ``weights.meta["categories"]``); detections of labels without a counterpart are dropped.
    """

    def __init__(
        self,
        model: TorchvisionModel,
        source_names: Sequence[str],
        class_names: tuple[str, ...],
        checksum: str,
        aliases: dict[str, str] | None = None,
        max_detections: int = 32,
        batch_size: int = 8,
        device: torch.device | str = "cpu",
    ) -> None:
        self.model = model
        self.class_names = tuple(class_names)
        self.checksum = checksum
        self.labels = label_map(
            source_names, class_names, COCO_ALIASES if aliases is None else aliases
        )
        self.max_detections = max_detections
        self.batch_size = batch_size
        self.device = torch.device(device)

    def detect(self, images: np.ndarray) -> Detections:
        height, width = images.shape[1:3]
        scale = np.array([width, height, width, height], np.float32)
        per_image = []
        with torch.inference_mode():
            for start in range(0, len(images), self.batch_size):
                batch = torch.from_numpy(images[start : start + self.batch_size]).to(self.device)
                inputs = list(batch.permute(0, 3, 1, 2).float().div(255.0))
                for output in self.model(inputs):
                    labels = self.labels[output["labels"].cpu().numpy()]
                    keep = labels >= 0
                    boxes = np.clip(output["boxes"].cpu().numpy()[keep] / scale, 0.0, 1.0)
                    per_image.append((boxes, labels[keep], output["scores"].cpu().numpy()[keep]))
        return pack_detections(per_image, self.max_detections)
