"""Trajectory records, the variance sampler and the FIFO buffer of Algorithm 1."""

import numpy as np
import pytest

from activeview.training.buffer import Trajectories, TrajectoryBuffer, trajectory_weights

REWARD = np.array(
    [[0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 1.0], [1.0, 1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 2.0]]
)  # variances 0, 0.25, 0, 0.75 (mean 0.25)


def make(n: int, horizon: int = 3, first: int = 0) -> Trajectories:
    """n distinguishable trajectories: the episode id counts up from ``first``."""
    episode = np.arange(first, first + n, dtype=np.int64)
    return Trajectories(
        episode=episode,
        slot=episode % 2,
        pose=np.tile(np.arange(horizon + 1, dtype=np.int64), (n, 1)) + episode[:, None],
        action=(episode[:, None] + np.arange(horizon)) % 7,
        reward=np.full((n, horizon), 0.1, np.float32) * episode[:, None].astype(np.float32),
    )


def assert_same(a: Trajectories, b: Trajectories) -> None:
    for name, value in a.to_arrays().items():
        other = b.to_arrays()[name]
        assert other.dtype == value.dtype
        np.testing.assert_array_equal(other, value)


def test_hindsight_returns_to_go_are_the_true_reward_tails():
    reward = np.array([[1.0, 0.0, 2.0], [0.5, 0.25, 0.125]], np.float32)
    t = Trajectories(
        episode=np.arange(2),
        slot=np.zeros(2, np.int64),
        pose=np.zeros((2, 4), np.int64),
        action=np.zeros((2, 3), np.int64),
        reward=reward,
    )
    np.testing.assert_allclose(t.rtg, [[3.0, 2.0, 2.0], [0.875, 0.375, 0.125]])
    assert t.rtg.dtype == np.float32
    np.testing.assert_allclose(t.returns, [3.0, 0.875])
    assert t.horizon == 3 and len(t) == 2


def test_from_rollout_takes_the_target_slot_from_the_bank(trajectories, scene_bank):
    slot = scene_bank.episodes.slot[trajectories.episode]
    np.testing.assert_array_equal(trajectories.slot, slot)
    np.testing.assert_array_equal(
        trajectories.pose[:, 0], scene_bank.episodes.pose[trajectories.episode]
    )
    reached = scene_bank.next_pose[trajectories.pose[:, :-1], trajectories.action]
    np.testing.assert_array_equal(trajectories.pose[:, 1:], reached)
    np.testing.assert_allclose(
        trajectories.reward, scene_bank.reward[trajectories.pose[:, 1:], slot[:, None]]
    )


def test_concat_take_and_array_round_trip():
    a, b = make(3), make(2, first=10)
    both = Trajectories.concat(a, b)
    np.testing.assert_array_equal(both.episode, [0, 1, 2, 10, 11])
    assert_same(both.take(np.array([3, 4])), b)
    assert_same(Trajectories.from_arrays(both.to_arrays()), both)
    with pytest.raises(ValueError, match="horizons 3 and 4"):
        Trajectories.concat(a, make(1, horizon=4))


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("pose", np.zeros((2, 4), np.int32), "pose must be a int64 array, got int32"),
        ("reward", np.zeros((2, 2), np.float32), r"shapes \(2, 3\) and \(2, 4\)"),
        ("action", np.full((2, 3), 7), r"action must lie in \[0, 7\)"),
        ("slot", np.zeros(3, np.int64), r"shape \(N,\)"),
        ("reward", np.full((2, 3), np.nan, np.float32), "finite"),
    ],
)
def test_invalid_trajectories_are_rejected_in_one_line(field, value, message):
    arrays = make(2).to_arrays()
    with pytest.raises(ValueError, match=message):
        Trajectories(**{**arrays, field: value})
    with pytest.raises(ValueError, match=r"lack the fields \['reward'\]"):
        Trajectories.from_arrays({k: v for k, v in arrays.items() if k != "reward"})


def test_variance_weights_follow_the_paper_with_a_floor():
    np.testing.assert_allclose(trajectory_weights(REWARD, "variance", 0.0), [0, 0.25, 0, 0.75])
    # floor 0.2 adds 0.2 * mean variance (0.05) to every weight: [0.05, 0.3, 0.05, 0.8] / 1.2
    np.testing.assert_allclose(
        trajectory_weights(REWARD, "variance", 0.2), np.array([0.05, 0.3, 0.05, 0.8]) / 1.2
    )
    flat = np.ones((3, 5))
    np.testing.assert_allclose(trajectory_weights(flat, "variance", 0.05), np.full(3, 1 / 3))


@pytest.mark.parametrize("scheme", ["length", "uniform"])
def test_length_weights_are_uniform_for_fixed_length_trajectories(scheme):
    np.testing.assert_allclose(trajectory_weights(REWARD, scheme, 0.05), np.full(4, 0.25))


def test_return_weights_are_a_softmax_of_episode_returns_at_the_temperature():
    reward = np.array([[0.0, 1.0], [1.0, 1.0], [0.0, 0.0]])  # returns 1, 2, 0
    expected = np.exp([1.0, 2.0, 0.0]) / np.exp([1.0, 2.0, 0.0]).sum()
    np.testing.assert_allclose(trajectory_weights(reward, "return", 0.05, 1.0), expected)
    sharp = trajectory_weights(reward, "return", 0.05, 0.01)
    np.testing.assert_allclose(sharp, [0, 1, 0], atol=1e-12)
    huge = trajectory_weights(reward * 1e4, "return", 0.05, 1.0)  # no overflow
    np.testing.assert_allclose(huge, [0, 1, 0], atol=1e-12)


def test_top_weights_are_uniform_over_the_best_returns_and_keep_ties():
    reward = np.array([[0.0, 3.0], [1.0, 0.0], [2.0, 2.0], [0.0, 0.0], [1.0, 1.0]])
    # returns 3, 1, 4, 0, 2: the best 40 % of 5 is 2 trajectories
    np.testing.assert_allclose(
        trajectory_weights(reward, "top", 0.0, top_fraction=0.4), [0.5, 0, 0.5, 0, 0]
    )
    # a fraction of 0.3 keeps ceil(1.5) = 2; 0.07 * 100 keeps 7, though it is 7.000...1 in floats
    np.testing.assert_allclose(
        trajectory_weights(reward, "top", 0.0, top_fraction=0.3), [0.5, 0, 0.5, 0, 0]
    )
    hundred = np.arange(100.0)[:, None]
    np.testing.assert_allclose(
        trajectory_weights(hundred, "top", 0.0, top_fraction=0.07),
        np.r_[np.zeros(93), np.full(7, 1 / 7)],
    )
    tied = np.array([[1.0], [1.0], [1.0], [0.0]])
    np.testing.assert_allclose(
        trajectory_weights(tied, "top", 0.0, top_fraction=0.25), [1 / 3, 1 / 3, 1 / 3, 0]
    )
    np.testing.assert_allclose(
        trajectory_weights(reward, "top", 0.0, top_fraction=1.0), np.full(5, 0.2)
    )


def test_top_weights_within_groups_keep_the_best_share_of_every_group():
    reward = np.array([[5.0], [1.0], [2.0], [0.0], [9.0], [3.0]])
    groups = np.array([7, 3, 7, 3, 5, 7])  # sizes 3, 2, 1: half keeps 2, 1 and 1
    weights = trajectory_weights(reward, "top", 0.0, top_fraction=0.5, groups=groups)
    np.testing.assert_allclose(weights, np.array([1, 1, 0, 0, 1, 1]) / 4)
    with pytest.raises(ValueError, match="one group per trajectory"):
        trajectory_weights(reward, "top", 0.0, top_fraction=0.5, groups=groups[:3])


def test_sampler_errors_name_the_config_key():
    with pytest.raises(ValueError, match="unknown data.sampler 'rank'"):
        trajectory_weights(REWARD, "rank", 0.05)
    with pytest.raises(ValueError, match="data.variance_floor must be non-negative"):
        trajectory_weights(REWARD, "variance", -0.1)
    with pytest.raises(ValueError, match="N>=1"):
        trajectory_weights(np.zeros((0, 4)), "variance", 0.05)
    with pytest.raises(ValueError, match="data.return_temperature must be positive"):
        trajectory_weights(REWARD, "return", 0.05, 0.0)
    for fraction in (0.0, 1.5):
        with pytest.raises(ValueError, match=r"data.top_fraction must lie in \(0, 1\]"):
            trajectory_weights(REWARD, "top", 0.05, top_fraction=fraction)


def test_fifo_evicts_the_oldest_trajectories_first():
    buffer = TrajectoryBuffer(capacity=5)
    assert len(buffer) == 0
    with pytest.raises(RuntimeError, match="empty"):
        _ = buffer.trajectories
    buffer.extend(make(3))
    buffer.extend(make(4, first=3))
    assert len(buffer) == 5 and buffer.added == 7
    np.testing.assert_array_equal(buffer.trajectories.episode, [2, 3, 4, 5, 6])
    buffer.extend(make(8, first=7))  # more than the capacity at once: the newest 5 stay
    np.testing.assert_array_equal(buffer.trajectories.episode, [10, 11, 12, 13, 14])
    assert buffer.added == 15


def test_the_buffer_tells_online_trajectories_from_its_offline_fill():
    buffer = TrajectoryBuffer(capacity=5)
    buffer.extend(make(3))
    np.testing.assert_array_equal(buffer.collected_online(), [False] * 3)
    buffer.extend(make(4, first=3))  # episodes 2..6 stay, 2 the last of the offline fill
    np.testing.assert_array_equal(buffer.collected_online(), [False, True, True, True, True])
    restored = TrajectoryBuffer(capacity=5)
    restored.load_state_dict(buffer.state_dict())
    np.testing.assert_array_equal(restored.collected_online(), buffer.collected_online())
    older = {key: value for key, value in buffer.state_dict().items() if key != "offline_count"}
    restored.load_state_dict(older)  # filled with one capacity, as every fill was before
    np.testing.assert_array_equal(restored.collected_online(), [False] * 3 + [True] * 2)


def test_buffer_state_round_trips_exactly():
    buffer = TrajectoryBuffer(capacity=4)
    empty = TrajectoryBuffer(capacity=4)
    empty.load_state_dict(buffer.state_dict())
    assert len(empty) == 0 and empty.added == 0
    buffer.extend(make(6))
    state = buffer.state_dict()
    buffer.extend(make(2, first=20))  # the saved state is a copy, unaffected by later changes
    restored = TrajectoryBuffer(capacity=4)
    restored.load_state_dict(state)
    assert restored.added == 6
    assert_same(restored.trajectories, make(6).take(slice(2, None)))
    with pytest.raises(ValueError, match="resume with the same data.buffer_size"):
        TrajectoryBuffer(capacity=3).load_state_dict(state)
    with pytest.raises(ValueError, match="data.buffer_size must be at least 1"):
        TrajectoryBuffer(capacity=0)
