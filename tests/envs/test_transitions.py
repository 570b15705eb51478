"""Invariants of the scene bank's transition table that every environment and policy relies on."""

import numpy as np

from activeview.world.catalog import Action

MOVES = [Action.MOVE_AHEAD, Action.MOVE_BACK, Action.MOVE_LEFT, Action.MOVE_RIGHT]


def test_rotating_left_then_right_returns_to_the_same_pose(scene_bank):
    bank, pose = scene_bank, np.arange(scene_bank.n_poses)
    left_right = bank.next_pose[bank.next_pose[pose, Action.ROTATE_LEFT], Action.ROTATE_RIGHT]
    right_left = bank.next_pose[bank.next_pose[pose, Action.ROTATE_RIGHT], Action.ROTATE_LEFT]
    np.testing.assert_array_equal(left_right, pose)
    np.testing.assert_array_equal(right_left, pose)


def test_every_transition_stays_inside_its_floor_plan(scene_bank):
    bank = scene_bank
    assert bank.next_pose.min() >= 0 and bank.next_pose.max() < bank.n_poses
    plan = np.broadcast_to(bank.pose_plan[:, None], bank.next_pose.shape)
    np.testing.assert_array_equal(bank.pose_plan[bank.next_pose], plan)


def test_stop_keeps_the_pose(scene_bank):
    bank = scene_bank
    np.testing.assert_array_equal(bank.next_pose[:, Action.STOP], np.arange(bank.n_poses))


def test_rotate_left_turns_one_heading_counter_clockwise_in_place(scene_bank):
    bank = scene_bank
    turned = bank.next_pose[:, Action.ROTATE_LEFT]
    np.testing.assert_array_equal(bank.pose_cell[turned], bank.pose_cell)
    expected = (bank.pose_heading.astype(np.int64) + 1) % bank.n_headings
    np.testing.assert_array_equal(bank.pose_heading[turned], expected)


def test_moves_keep_the_heading_and_either_fail_or_change_the_cell(scene_bank):
    bank = scene_bank
    reached = bank.next_pose[:, MOVES]
    heading = np.broadcast_to(bank.pose_heading[:, None], reached.shape)
    np.testing.assert_array_equal(bank.pose_heading[reached], heading)
    failed = reached == np.arange(bank.n_poses)[:, None]
    moved_cell = np.any(bank.pose_cell[reached] != bank.pose_cell[:, None], axis=2)
    np.testing.assert_array_equal(moved_cell, ~failed)


def test_episodes_start_inside_the_bank_with_a_real_target(scene_bank):
    bank = scene_bank
    assert len(bank.episodes) > 0
    assert bank.episodes.pose.min() >= 0 and bank.episodes.pose.max() < bank.n_poses
    assert np.all(bank.target_class(bank.episodes.pose, bank.episodes.slot) >= 0)
