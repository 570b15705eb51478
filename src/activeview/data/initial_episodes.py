"""The paper's initial-episode rules (Section V-A): poses worth starting an episode from."""

from __future__ import annotations

import numpy as np

from activeview.world.config import EpisodeRules


def initial_episodes(
    reward: np.ndarray,
    gt_box: np.ndarray,
    pose_xy: np.ndarray,
    target_xyz: np.ndarray,
    rules: EpisodeRules,
    resolution: int,
) -> tuple[np.ndarray, np.ndarray]:
    """(pose, slot) pairs where the target is visible but poorly detected and still far away.

    A pair qualifies when its reward is below ``rules.max_reward``, the target's visible box
    covers more than the area threshold (scaled from 300x300 to ``resolution``), and the robot
    stands more than ``rules.min_distance`` metres from the target's centre (on the floor plane).
    """
    box = gt_box * resolution
    area = (box[..., 2] - box[..., 0]) * (box[..., 3] - box[..., 1])  # (P, S)
    distance = np.linalg.norm(pose_xy[:, None, :] - target_xyz[None, :, :2], axis=-1)
    ok = (reward < rules.max_reward) & (area > rules.min_box_area(resolution))
    ok &= distance > rules.min_distance
    pose, slot = np.nonzero(ok)
    return pose.astype(np.int32), slot.astype(np.int16)
