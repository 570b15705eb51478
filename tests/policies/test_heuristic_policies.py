"""The Random and Expert baselines."""

import numpy as np
import pytest

from activeview.policies import ExpertPolicy, RandomPolicy, expert_actions, make_policy
from activeview.world.catalog import Action


def heading_direction(bank, pose, turn=0.0):
    yaw = bank.pose_heading[pose] * 2 * np.pi / bank.n_headings + turn
    return np.stack([np.cos(yaw), np.sin(yaw)], axis=1)


@pytest.mark.parametrize(
    ("half_steps", "distance", "expected"),
    [
        (0.0, 3.0, Action.MOVE_AHEAD),
        (0.0, 1.0, Action.STOP),
        (0.9, 3.0, Action.MOVE_AHEAD),  # within half a heading step counts as centred
        (-0.9, 1.0, Action.STOP),
        (1.1, 3.0, Action.ROTATE_LEFT),
        (-1.1, 1.0, Action.ROTATE_RIGHT),
    ],
)
def test_expert_faces_the_target_then_walks_to_the_stop_distance(
    scene_bank, half_steps, distance, expected
):
    pose = np.arange(0, scene_bank.n_poses, 7)
    turn = half_steps * np.pi / scene_bank.n_headings
    target = scene_bank.pose_xy[pose] + distance * heading_direction(scene_bank, pose, turn)
    actions = expert_actions(scene_bank, pose, target, stop_distance=1.5)
    assert actions.dtype == np.int64
    np.testing.assert_array_equal(actions, expected)


def test_expert_turns_the_short_way_round(scene_bank):
    pose = np.arange(0, scene_bank.n_poses, 7)
    for turn, expected in ((np.pi - 0.1, Action.ROTATE_LEFT), (0.1 - np.pi, Action.ROTATE_RIGHT)):
        target = scene_bank.pose_xy[pose] + 3.0 * heading_direction(scene_bank, pose, turn)
        np.testing.assert_array_equal(expert_actions(scene_bank, pose, target, 1.5), expected)


def test_expert_keeps_walking_into_an_obstacle(scene_bank):
    bank = scene_bank
    blocked = np.flatnonzero(bank.next_pose[:, Action.MOVE_AHEAD] == np.arange(bank.n_poses))
    target = bank.pose_xy[blocked] + 3.0 * heading_direction(bank, blocked)
    actions = expert_actions(bank, blocked, target, stop_distance=1.5)
    np.testing.assert_array_equal(actions, Action.MOVE_AHEAD)


def test_random_policy_is_seeded_and_uniform_over_all_actions(scene_bank):
    info = {"pose": np.zeros(5000, dtype=np.int64)}
    policy = RandomPolicy()
    policy.reset(scene_bank, info["pose"], info["pose"], 10, seed=1)
    first = policy.act({}, info, 0)
    policy.reset(scene_bank, info["pose"], info["pose"], 10, seed=1)
    np.testing.assert_array_equal(policy.act({}, info, 0), first)
    assert first.dtype == np.int64
    counts = np.bincount(first, minlength=7)
    assert counts.size == 7 and counts.min() > 600


def test_policies_refuse_to_act_before_reset():
    with pytest.raises(RuntimeError, match="reset"):
        RandomPolicy().act({}, {"pose": np.zeros(1, dtype=np.int64)}, 0)


def test_make_policy_builds_fresh_policies_and_names_the_valid_ones():
    assert isinstance(make_policy("expert"), ExpertPolicy)
    assert make_policy("random") is not make_policy("random")
    with pytest.raises(ValueError, match="unknown policy 'dt': expected one of random, expert"):
        make_policy("dt")
