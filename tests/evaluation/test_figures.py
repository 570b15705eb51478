"""Figures are valid PNGs of the documented pixel sizes."""

import dataclasses

import cv2
import numpy as np
import pytest

from activeview.envs import BatchedEnv
from activeview.evaluation import plot_episode, plot_reward_map, plot_rtg_curve, rollout
from activeview.evaluation.diagnostics import RTGCurve
from activeview.evaluation.figures import plot_rtg_curves
from activeview.policies import ExpertPolicy

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def read_png(path):
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert image is not None
    return image


def test_episode_strip_shows_every_frame_of_an_episode(scene_bank, tmp_path):
    env = BatchedEnv(scene_bank, horizon=10, images=False)
    records = rollout(ExpertPolicy(), env, np.arange(4), seed=0)
    path = plot_episode(scene_bank, records, 2, tmp_path / "strip" / "episode.png", 80)
    height, width = scene_bank.image_size
    image = read_png(path)
    assert image.shape[:2] == (2 * 80, 11 * round(80 * width / height))
    assert image.std() > 0


def test_reward_map_is_a_square_png(scene_bank, tmp_path):
    plan, slot = int(scene_bank.episode_plan()[0]), int(scene_bank.episodes.slot[0])
    path = plot_reward_map(scene_bank, plan, slot, tmp_path / "map.png", size=300)
    image = read_png(path)
    assert image.shape[:2] == (300, 300)


def test_reward_map_of_an_empty_slot_is_an_error(scene_bank, tmp_path):
    empty = dataclasses.replace(scene_bank, object_class=np.full_like(scene_bank.object_class, -1))
    with pytest.raises(ValueError, match="holds no object"):
        plot_reward_map(empty, plan=0, slot=0, path=tmp_path / "map.png")


def test_rtg_curve_is_a_png_of_its_size(tmp_path):
    returns = np.array([1.0, 1.5, 1.2])[:, None] + np.linspace(-1.0, 1.0, 9)[None]
    curve = RTGCurve(np.array([2.0, 6.0, 10.0]), returns, expert_reward_mean=1.4)
    image = read_png(plot_rtg_curve(curve, tmp_path / "rtg.png", size=(320, 200)))
    assert image.shape[:2] == (200, 320) and image.std() > 0


def test_rtg_curves_of_several_levers_are_one_png_of_its_size(tmp_path):
    targets = np.array([2.0, 6.0, 10.0])
    curves = {"a": np.array([[1.0, 2.0, 3.0], [1.2, 2.1, 2.8]]), "b": np.ones((3, 3))}
    image = read_png(plot_rtg_curves(targets, curves, tmp_path / "rtg.png", size=(320, 200)))
    assert image.shape[:2] == (200, 320) and image.std() > 0
