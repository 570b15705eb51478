import numpy as np
import pytest

from activeview.detection.interface import Detections, pack_detections
from activeview.detection.reward import box_iou, reward_table

TARGET = np.array([0.25, 0.25, 0.75, 0.75], np.float32)  # binary fractions: exact IoUs
N_CLASSES = 4


def one_view(*detections: tuple[list[float], int, float]) -> Detections:
    """A single view's detections from ``(box, label, score)`` triples, padded to 8."""
    boxes = np.array([d[0] for d in detections], np.float32).reshape(-1, 4)
    labels = np.array([d[1] for d in detections], np.int16)
    scores = np.array([d[2] for d in detections], np.float32)
    return pack_detections([(boxes, labels, scores)], max_detections=8)


def score_target(detections: Detections, target_class: int = 1, box: np.ndarray = TARGET):
    return reward_table(detections, box[None, None], np.array([target_class]), N_CLASSES)


def test_box_iou_known_values() -> None:
    a = np.array([0.0, 0.0, 2.0, 2.0])
    assert box_iou(a, a) == pytest.approx(1.0)
    assert box_iou(a, np.array([1.0, 1.0, 3.0, 3.0])) == pytest.approx(1 / 7)
    assert box_iou(a, np.array([1.0, 0.0, 3.0, 2.0])) == pytest.approx(1 / 3)
    assert box_iou(a, np.array([2.0, 2.0, 3.0, 3.0])) == 0.0  # touching corners
    assert box_iou(np.zeros(4), np.zeros(4)) == 0.0  # degenerate boxes do not divide by zero


def test_box_iou_broadcasts_pairwise() -> None:
    a = np.array([[0, 0, 1, 1], [0, 0, 2, 2]], np.float32)
    b = np.array([[0, 0, 1, 1], [0, 0, 2, 1], [5, 5, 6, 6]], np.float32)
    expected = np.array([[1.0, 0.5, 0.0], [0.25, 0.5, 0.0]])
    np.testing.assert_allclose(box_iou(a[:, None], b[None]), expected)


def test_reward_is_best_same_class_match() -> None:
    table = score_target(
        one_view(
            ([0.25, 0.25, 0.75, 0.75], 1, 0.6),
            ([0.25, 0.25, 0.75, 0.625], 1, 0.8),  # best match, IoU 0.75
            ([0.25, 0.25, 0.75, 0.75], 2, 0.95),  # wrong class
            ([0.5, 0.5, 1.0, 1.0], 1, 0.9),  # right class, IoU 1/7
        )
    )
    assert table.reward[0, 0] == pytest.approx(0.8)
    np.testing.assert_allclose(table.target_box[0, 0], [0.25, 0.25, 0.75, 0.625])
    assert table.matched[0, 0] == 2
    np.testing.assert_array_equal(table.class_counts[0], [0, 3, 1, 0])


def test_wrong_class_or_poor_overlap_give_zero() -> None:
    wrong_class = score_target(one_view(([0.25, 0.25, 0.75, 0.75], 3, 0.9)))
    poor_overlap = score_target(one_view(([0.25, 0.25, 0.5, 0.625], 1, 0.9)))  # IoU 0.375
    for table in (wrong_class, poor_overlap):
        assert table.reward[0, 0] == 0.0
        assert not table.target_box.any()
        assert table.matched[0, 0] == 0


def test_iou_exactly_half_counts() -> None:
    table = score_target(one_view(([0.25, 0.25, 0.5, 0.75], 1, 0.7)))
    assert table.reward[0, 0] == pytest.approx(0.7)


def test_invisible_target_and_empty_slot_give_zero() -> None:
    detections = one_view(([0.0, 0.0, 0.0, 0.0], 1, 0.9), ([0.25, 0.25, 0.75, 0.75], 1, 0.9))
    invisible = score_target(detections, box=np.zeros(4, np.float32))
    empty_slot = score_target(detections, target_class=-1)
    for table in (invisible, empty_slot):
        assert table.reward[0, 0] == 0.0
        assert table.matched[0, 0] == 0


def test_unconfident_match_is_rewarded_but_not_counted() -> None:
    table = score_target(one_view(([0.25, 0.25, 0.75, 0.75], 1, 0.3)))
    assert table.reward[0, 0] == pytest.approx(0.3)
    assert table.matched[0, 0] == 0
    assert not table.class_counts.any()


def test_vectorised_over_views_and_slots_with_per_view_classes() -> None:
    near = one_view(([0.25, 0.25, 0.75, 0.75], 1, 0.9), ([0.7, 0.7, 0.9, 0.9], 2, 0.6))
    far = one_view(([0.7, 0.7, 0.9, 0.9], 2, 0.4))
    detections = Detections.concatenate([near, far])
    gt_boxes = np.array(
        [[TARGET, [0.7, 0.7, 0.9, 0.9], np.zeros(4)], [TARGET, [0.7, 0.7, 0.9, 0.9], TARGET]],
        np.float32,
    )
    gt_classes = np.array([[1, 2, -1], [1, 2, 1]])
    table = reward_table(detections, gt_boxes, gt_classes, N_CLASSES)
    np.testing.assert_allclose(table.reward, [[0.9, 0.6, 0.0], [0.0, 0.4, 0.0]])
    np.testing.assert_array_equal(table.matched, [[1, 1, 0], [0, 0, 0]])
    np.testing.assert_array_equal(table.class_counts, [[0, 1, 1, 0], [0, 0, 0, 0]])
    assert table.reward.dtype == np.float32 and table.matched.dtype == np.int16


def test_pack_detections_sorts_truncates_and_pads() -> None:
    boxes = np.tile(TARGET, (3, 1))
    packed = pack_detections(
        [(boxes, np.array([0, 1, 2]), np.array([0.2, 0.9, 0.5])), (boxes[:0], [], [])],
        max_detections=2,
    )
    np.testing.assert_array_equal(packed.labels, [[1, 2], [-1, -1]])
    np.testing.assert_allclose(packed.scores, [[0.9, 0.5], [0.0, 0.0]])
    assert packed.boxes.shape == (2, 2, 4) and not packed.boxes[1].any()
