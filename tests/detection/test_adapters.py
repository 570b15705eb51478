import numpy as np
import torch

from activeview.detection.adapters import TorchvisionDetector, label_map
from activeview.detection.interface import Detector
from activeview.world.catalog import OBJECT_CLASSES

COCO_LIKE = ("__background__", "chair", "couch", "dining table", "tv")


def fake_torchvision_model(images: list[torch.Tensor]) -> list[dict[str, torch.Tensor]]:
    """Detects a couch, a dining table and a chair in pixels, whatever the image."""
    height, width = images[0].shape[1:]
    boxes = torch.tensor(
        [[0.0, 0.0, width / 2, height / 2], [1, 1, 2, 2], [-4.0, 8, 16, 2 * height]]
    )
    output = {
        "boxes": boxes,
        "labels": torch.tensor([2, 3, 1]),
        "scores": torch.tensor([0.4, 0.99, 0.8]),
    }
    return [output for _ in images]


def test_label_map_uses_aliases() -> None:
    mapped = label_map(COCO_LIKE, OBJECT_CLASSES, {"couch": "sofa"})
    expected = [-1, OBJECT_CLASSES.index("chair"), OBJECT_CLASSES.index("sofa"), -1, -1]
    np.testing.assert_array_equal(mapped, expected)


def test_torchvision_detector_maps_normalises_and_sorts() -> None:
    detector = TorchvisionDetector(
        fake_torchvision_model, COCO_LIKE, OBJECT_CLASSES, "fake", max_detections=4, batch_size=2
    )
    assert isinstance(detector, Detector)
    detections = detector.detect(np.zeros((3, 32, 64, 3), np.uint8))

    chair, sofa = OBJECT_CLASSES.index("chair"), OBJECT_CLASSES.index("sofa")
    assert detections.labels.tolist() == [[chair, sofa, -1, -1]] * 3  # the dining table is dropped
    np.testing.assert_allclose(detections.scores[0], [0.8, 0.4, 0.0, 0.0])
    np.testing.assert_allclose(detections.boxes[0, 0], [0.0, 0.25, 0.25, 1.0])  # clipped
    np.testing.assert_allclose(detections.boxes[0, 1], [0.0, 0.0, 0.5, 0.5])
