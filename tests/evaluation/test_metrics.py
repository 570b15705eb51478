"""Metrics on hand-computed records."""

import numpy as np
import pytest

from activeview.evaluation import Rollout, compute_metrics


def records(reward, matched, classes):
    reward = np.array(reward, dtype=np.float32)
    n_episodes, horizon = reward.shape
    return Rollout(
        episode=np.arange(n_episodes),
        pose=np.zeros((n_episodes, horizon + 1), dtype=np.int64),
        action=np.zeros((n_episodes, horizon), dtype=np.int64),
        reward=reward,
        matched_detections=np.array(matched, dtype=np.int16),
        class_detections=np.array(classes, dtype=np.int16),
    )


def test_metrics_of_hand_computed_records():
    metrics = compute_metrics(
        records(
            reward=[[0.0, 0.0, 0.0, 0.4], [1.0, 1.0, 1.0, 1.0], [0.5, 0.5, 0.9, 0.6]],
            matched=[[0, 0, 0, 0], [1, 1, 2, 1], [0, 1, 0, 1]],
            classes=[[1, 0, 0, 0], [1, 1, 3, 1], [0, 1, 1, 1]],
        )
    )
    returns = np.array([0.4, 4.0, 2.5])
    assert metrics.episodes == 3
    assert metrics.reward_mean == pytest.approx(returns.mean())
    assert metrics.reward_std == pytest.approx(returns.std())
    assert metrics.recall == pytest.approx(6 / 12)  # steps with a hit
    assert metrics.precision == pytest.approx(6 / 10)  # the duplicate match is a false positive
    assert metrics.failure_rate == pytest.approx(1 / 3)  # only 0.4 < 0.5
    assert metrics.histogram.edges == [0, 1, 2, 3, 4]
    assert metrics.histogram.counts == [1, 0, 1, 1]  # a perfect return falls in the last bin


def test_precision_without_any_confident_detection_is_zero():
    metrics = compute_metrics(records([[0.1, 0.2]], matched=[[0, 0]], classes=[[0, 0]]))
    assert metrics.precision == 0.0 and metrics.recall == 0.0 and metrics.failure_rate == 1.0


def test_metrics_need_episodes():
    with pytest.raises(ValueError, match="without episodes"):
        compute_metrics(records(np.zeros((0, 10)), np.zeros((0, 10)), np.zeros((0, 10))))


def test_take_selects_episodes_of_every_field():
    full = records([[0.1], [0.2], [0.3]], matched=[[0], [1], [0]], classes=[[1], [1], [0]])
    part = full.take(np.array([False, True, True]))
    np.testing.assert_array_equal(part.episode, [1, 2])
    np.testing.assert_array_equal(part.hit, [[True], [False]])
    assert part.pose.shape == (2, 2)
