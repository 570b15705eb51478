import json

import numpy as np
import pytest
import torch

from activeview.detection.centernet import CenterNetConfig, CenterNetDetector
from activeview.detection.checkpoint import DetectorWeightsError, load_detector, save_detector
from activeview.detection.interface import Detections
from activeview.detection.training import (
    DetectionSamples,
    DetectorFit,
    TrainConfig,
    augment,
    evaluate_map,
    fit_detector,
    warmup_cosine,
)

CLASSES = ("red", "green", "blue")
TINY = CenterNetConfig(n_classes=3, widths=(8, 16, 32, 32), neck_width=16)
QUICK = TrainConfig(epochs=8, batch_size=32, lr=1e-2, warmup_steps=10, seed=0)


@pytest.fixture(scope="module")
def fitted(rectangles) -> DetectorFit:
    return fit_detector(rectangles, TINY, QUICK, progress=False)


def test_training_learns_held_out_rectangles(fitted: DetectorFit, held_out_rectangles) -> None:
    losses = [epoch["total"] for epoch in fitted.history]
    assert len(losses) == QUICK.epochs and losses[-1] < 0.5 * losses[0]
    metrics = evaluate_map(CenterNetDetector(fitted.model, CLASSES, "sha"), held_out_rectangles)
    assert metrics["map_50"] > 0.6 and metrics["map"] > 0.25
    assert set(metrics) == {"map", "map_50", "map_75", "ap/red", "ap/green", "ap/blue"}


def test_training_is_seeded(rectangles) -> None:
    config = TrainConfig(epochs=1, batch_size=64, warmup_steps=2, seed=3)
    first, second = (fit_detector(rectangles[:128], TINY, config, False) for _ in range(2))
    for a, b in zip(
        first.model.state_dict().values(), second.model.state_dict().values(), strict=True
    ):
        torch.testing.assert_close(a, b)


class Oracle:
    """Returns the ground truth of ``samples`` in order, as ``evaluate_map`` asks for it."""

    class_names, checksum = CLASSES, "oracle"

    def __init__(self, samples: DetectionSamples) -> None:
        self.samples, self.seen = samples, 0

    def detect(self, images: np.ndarray) -> Detections:
        truth = self.samples[self.seen : self.seen + len(images)]
        self.seen += len(images)
        return Detections(truth.boxes, truth.labels, (truth.labels >= 0).astype(np.float32))


def test_evaluate_map_of_ground_truth_is_perfect(held_out_rectangles) -> None:
    metrics = evaluate_map(Oracle(held_out_rectangles), held_out_rectangles, batch_size=5)
    assert metrics["map"] == pytest.approx(1.0) and metrics["map_50"] == pytest.approx(1.0)


def test_augment_flips_boxes_with_images() -> None:
    images = torch.zeros(64, 3, 8, 8)
    images[..., :2] = 1.0  # a bright band on the left edge
    boxes = torch.tensor([[[0.0, 0.0, 0.25, 1.0], [0.0, 0.0, 0.0, 0.0]]]).repeat(64, 1, 1)
    labels = torch.tensor([[0, -1]]).repeat(64, 1)
    config = TrainConfig(jitter=0.0)
    out, out_boxes = augment(images, boxes, labels, config, torch.Generator().manual_seed(0))

    flipped = out[:, 0, 0, -1] == 1.0
    assert 0 < flipped.sum() < 64
    assert torch.equal(
        out_boxes[flipped, 0], torch.tensor([0.75, 0.0, 1.0, 1.0]).expand(int(flipped.sum()), 4)
    )
    assert torch.equal(out_boxes[~flipped], boxes[~flipped])
    assert not out_boxes[:, 1].any()  # padding stays all-zero


def test_warmup_cosine_schedule() -> None:
    assert warmup_cosine(0, 10, 110) == pytest.approx(0.1)
    assert warmup_cosine(9, 10, 110) == pytest.approx(1.0)
    assert warmup_cosine(60, 10, 110) == pytest.approx(0.5)
    assert warmup_cosine(110, 10, 110) == pytest.approx(0.0)


def test_save_load_round_trip_and_card(fitted: DetectorFit, held_out_rectangles, tmp_path) -> None:
    path = tmp_path / "rect.pt"
    checksum = save_detector(fitted.model, CLASSES, path, {"note": "test"})
    card = json.loads(path.with_suffix(".json").read_text())
    assert card["sha256"] == checksum and card["note"] == "test"

    loaded = load_detector(path, max_detections=10)
    original = CenterNetDetector(fitted.model, CLASSES, checksum, max_detections=10)
    images = held_out_rectangles.images[:8]
    a, b = loaded.detect(images), original.detect(images)
    assert loaded.checksum == checksum and loaded.class_names == CLASSES
    np.testing.assert_allclose(a.scores, b.scores, atol=2e-2)  # weights are stored as float16


def test_corrupt_or_missing_weights_name_the_fix(fitted: DetectorFit, tmp_path) -> None:
    path = tmp_path / "rect.pt"
    save_detector(fitted.model, CLASSES, path, {})
    with path.open("ab") as handle:
        handle.write(b"tampered")
    with pytest.raises(
        DetectorWeightsError, match=r"rect\.pt have sha256 .*activeview detector fit"
    ):
        load_detector(path)
    with pytest.raises(DetectorWeightsError, match=r"missing\.pt are missing: retrain with"):
        load_detector(tmp_path / "missing.pt")
