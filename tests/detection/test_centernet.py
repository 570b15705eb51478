import math

import numpy as np
import pytest
import torch

from activeview.detection.centernet import (
    CenterNet,
    CenterNetConfig,
    CenterNetDetector,
    CenterNetOutput,
    decode,
    focal_loss,
    make_targets,
)
from activeview.detection.interface import Detector

TINY = CenterNetConfig(n_classes=3, widths=(8, 8, 16, 16), neck_width=8)


def test_focal_loss_known_values() -> None:
    logits = torch.zeros(1, 1, 1, 3)  # every probability is 0.5
    target = torch.tensor([[[[1.0, 0.0, 0.5]]]])
    # positive: -log(.5) * .5^2; negatives: -log(.5) * .5^2 * (1 - t)^4 with t = 0 and t = .5
    expected = math.log(2) * 0.25 * (1 + 1 + 0.5**4)
    assert focal_loss(logits, target).item() == pytest.approx(expected, rel=1e-6)


def test_focal_loss_rewards_confident_correct_heatmaps() -> None:
    target = torch.zeros(1, 1, 4, 4)
    target[0, 0, 1, 2] = 1.0
    good = torch.where(target > 0, 6.0, -6.0)
    assert focal_loss(good, target) < 1e-3 < focal_loss(-good, target)


def test_make_targets_known_values() -> None:
    boxes = torch.tensor([[[0.0, 0.0, 1.0, 1.0], [0.25, 0.25, 0.5, 0.75], [0.9, 0.9, 1.0, 1.0]]])
    labels = torch.tensor([[2, 0, -1]])
    targets = make_targets(boxes, labels, n_classes=3, output_hw=(8, 8))

    assert targets.heatmap.shape == (1, 3, 8, 8)
    assert targets.heatmap[0, 2, 4, 4] == 1.0  # whole-image box: centre cell (x=4, y=4)
    assert targets.heatmap[0, 0, 4, 3] == 1.0  # cells x in [2, 4], y in [2, 6]: centre (3, 4)
    assert targets.heatmap[0, 1].max() == 0.0  # padding splats nothing
    sigma = 0.54 * 8 / 6
    assert targets.heatmap[0, 2, 4, 5].item() == pytest.approx(math.exp(-1 / (2 * sigma**2)))
    assert targets.heatmap.eq(1.0).sum() == 2

    assert targets.cell[0, :2].tolist() == [4 * 8 + 4, 4 * 8 + 3]
    assert targets.mask.tolist() == [[True, True, False]]
    torch.testing.assert_close(targets.log_size[0, 1], torch.tensor([2.0, 4.0]).log())
    torch.testing.assert_close(targets.offset[0, :2], torch.zeros(2, 2))


def perfect_output(targets, n_classes: int) -> CenterNetOutput:
    """The output a perfect network would give for ``targets``."""
    height, width = targets.heatmap.shape[-2:]
    heatmap = torch.logit(targets.heatmap.clamp(1e-4, 1 - 1e-4))
    dense = [torch.zeros(1, 2, height * width) for _ in range(2)]
    for value, out in zip((targets.log_size, targets.offset), dense, strict=True):
        cells = targets.cell[targets.mask]
        out[0, :, cells] = value[targets.mask].T
    log_size, offset = (out.view(1, 2, height, width) for out in dense)
    return CenterNetOutput(heatmap, log_size, offset)


def test_decode_inverts_targets() -> None:
    boxes = torch.tensor([[[0.1, 0.2, 0.4, 0.9], [0.55, 0.05, 0.95, 0.35]]])
    labels = torch.tensor([[1, 2]])
    targets = make_targets(boxes, labels, n_classes=3, output_hw=(16, 16))
    found, found_labels, scores = decode(perfect_output(targets, 3), 5, score_threshold=0.5)

    assert found.shape == (1, 5, 4) and found_labels.shape == scores.shape == (1, 5)
    assert sorted(found_labels[0, :2].tolist()) == [1, 2]
    order = found_labels[0, :2].argsort()
    torch.testing.assert_close(found[0, :2][order], boxes[0], atol=1e-4, rtol=0)
    assert found_labels[0, 2:].eq(-1).all() and scores[0, 2:].eq(0).all()
    assert found[0, 2:].eq(0).all()


def test_decode_suppresses_non_peaks_sorts_and_pads() -> None:
    heatmap = torch.full((2, 1, 4, 4), -10.0)
    heatmap[0, 0, 1, 1], heatmap[0, 0, 1, 2] = 2.0, 1.0  # neighbour of a stronger peak
    heatmap[0, 0, 3, 3] = 3.0
    zeros = torch.zeros(2, 2, 4, 4)
    boxes, labels, scores = decode(CenterNetOutput(heatmap, zeros, zeros), 20, 0.05)

    assert boxes.shape == (2, 20, 4)  # more slots than cells: padded
    torch.testing.assert_close(scores[0, :2], torch.sigmoid(torch.tensor([3.0, 2.0])))
    assert labels[0].tolist() == [0, 0] + [-1] * 18
    assert labels[1].eq(-1).all()  # nothing above threshold in the second image
    # the peak at cell (3, 3) with zero offset and unit size spans cells [2.5, 3.5] of 4
    torch.testing.assert_close(boxes[0, 0], torch.tensor([0.625, 0.625, 0.875, 0.875]))


def test_model_output_shapes_on_non_square_input() -> None:
    output = CenterNet(TINY)(torch.rand(2, 3, 32, 64))
    assert output.heatmap.shape == (2, 3, 8, 16)
    assert output.log_size.shape == output.offset.shape == (2, 2, 8, 16)


def test_detector_interface_and_chunking() -> None:
    torch.manual_seed(0)
    images = np.random.default_rng(0).integers(0, 256, (5, 32, 32, 3), dtype=np.uint8)
    model = CenterNet(TINY)
    one_chunk = CenterNetDetector(model, ("a", "b", "c"), "sha", max_detections=7)
    small_chunks = CenterNetDetector(model, ("a", "b", "c"), "sha", max_detections=7, batch_size=2)
    assert isinstance(one_chunk, Detector)

    detections = one_chunk.detect(images)
    assert detections.boxes.shape == (5, 7, 4) and detections.boxes.dtype == np.float32
    assert detections.labels.dtype == np.int16 and detections.scores.dtype == np.float32
    assert (np.diff(detections.scores, axis=1) <= 0).all()
    assert ((detections.boxes >= 0) & (detections.boxes <= 1)).all()
    np.testing.assert_allclose(small_chunks.detect(images).scores, detections.scores, atol=1e-6)
    assert len(one_chunk.detect(images[:0])) == 0


def test_detector_rejects_bad_images() -> None:
    detector = CenterNetDetector(CenterNet(TINY), ("a", "b", "c"), "sha")
    with pytest.raises(ValueError, match="multiple of 16"):
        detector.detect(np.zeros((1, 40, 32, 3), np.uint8))
    with pytest.raises(ValueError, match="uint8"):
        detector.detect(np.zeros((1, 32, 32, 3), np.float32))
