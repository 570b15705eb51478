"""Figures are valid PNGs of the documented pixel sizes."""

import cv2
import numpy as np
import pytest

from activeview.envs import BatchedEnv
from activeview.evaluation import plot_episode, plot_reward_map, rollout
from activeview.policies import ExpertPolicy

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def read_png(path):
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert image is not None
    return image


def test_episode_strip_shows_every_frame_of_an_episode(synthetic_bank, tmp_path):
    env = BatchedEnv(synthetic_bank, horizon=10, images=False)
    records = rollout(ExpertPolicy(), env, np.arange(4), seed=0)
    path = plot_episode(synthetic_bank, records, 2, tmp_path / "strip" / "episode.png", 80)
    height, width = synthetic_bank.image_size
    image = read_png(path)
    assert image.shape[:2] == (2 * 80, 11 * round(80 * width / height))
    assert image.std() > 0


def test_reward_map_is_a_square_png(synthetic_bank, tmp_path):
    path = plot_reward_map(synthetic_bank, plan=1, slot=0, path=tmp_path / "map.png", size=300)
    image = read_png(path)
    assert image.shape[:2] == (300, 300)


def test_reward_map_of_an_empty_slot_is_an_error(synthetic_bank, tmp_path):
    empty = int(np.flatnonzero(synthetic_bank.object_class[0] < 0)[0])
    with pytest.raises(ValueError, match="holds no object"):
        plot_reward_map(synthetic_bank, plan=0, slot=empty, path=tmp_path / "map.png")
