import numpy as np

from activeview.data.initial_episodes import initial_episodes
from activeview.world.config import EpisodeRules


def test_initial_episodes_apply_the_papers_three_rules():
    rules = EpisodeRules(max_reward=0.2, min_box_area_at_300=200.0, min_distance=3.0)
    resolution = 150  # the 200 px threshold at 300x300 becomes 50 px
    big = [0.0, 0.0, 0.1, 0.1]  # 15 x 15 = 225 px
    small = [0.0, 0.0, 0.04, 0.04]  # 6 x 6 = 36 px
    gt_box = np.array([[big, big], [big, small], [big, big]], dtype=np.float32)
    reward = np.array([[0.1, 0.1], [0.5, 0.1], [0.1, 0.1]], dtype=np.float32)
    pose_xy = np.array([[0.0, 0.0], [0.0, 0.0], [2.0, 0.0]], dtype=np.float32)
    targets = np.array([[4.0, 0.0, 0.5], [0.0, 3.5, 0.5]], dtype=np.float32)
    pose, slot = initial_episodes(reward, gt_box, pose_xy, targets, rules, resolution)
    # pose 1: slot 0 rewarded too well, slot 1 too small; pose 2: slot 0 is 2 m away.
    assert list(zip(pose.tolist(), slot.tolist(), strict=True)) == [(0, 0), (0, 1), (2, 1)]


def test_area_threshold_scales_with_resolution():
    rules = EpisodeRules()
    assert rules.min_box_area(300) == 200.0
    assert np.isclose(rules.min_box_area(96), 200.0 * (96 / 300) ** 2)
