"""The registered gymnasium environment ``activeview/ActiveObjectDetection-v0``."""

import dataclasses
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from activeview.envs import ENV_ID
from activeview.envs.batched import TARGET_FIELDS
from activeview.world.catalog import CATEGORIES


@pytest.fixture
def env(scene_bank):
    env = gym.make(ENV_ID, bank=scene_bank)
    yield env
    env.close()


@pytest.mark.parametrize("images", [True, False])
def test_passes_the_gymnasium_env_checker_without_warnings(scene_bank, images):
    env = gym.make(ENV_ID, bank=scene_bank, images=images)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def test_spaces_are_the_papers(env, scene_bank):
    height, width = scene_bank.image_size
    assert env.action_space == gym.spaces.Discrete(7)
    assert env.observation_space["rgb"].shape == (height, width, 3)
    assert env.observation_space["depth"].shape == (height, width, 1)
    assert env.observation_space["target"].shape == (len(TARGET_FIELDS),)


def test_an_episode_stays_in_the_observation_space_and_truncates_at_ten_steps(env):
    obs, info = env.reset(seed=3)
    assert obs in env.observation_space
    assert set(info) >= {"pose", "hit", "matched_detections", "class_detections"}
    flags = []
    for action in range(10):
        obs, reward, terminated, truncated, info = env.step(action % 7)
        assert obs in env.observation_space
        assert isinstance(reward, float) and 0.0 <= reward <= 1.0
        flags.append((terminated, truncated))
    assert flags == [(False, False)] * 9 + [(False, True)]


def test_the_horizon_is_a_config_key(scene_bank):
    env = gym.make(ENV_ID, bank=scene_bank, horizon=3)
    env.reset(seed=0)
    assert [env.step(6)[3] for _ in range(3)] == [False, False, True]


@pytest.mark.parametrize("action", [7, -1, 2.0, "MoveAhead"])
def test_an_invalid_action_is_a_one_line_error_naming_it_and_the_valid_range(env, action):
    env.reset(seed=0)
    with pytest.raises(
        ValueError, match=r"invalid action .*expected an integer in \[0, 6\]"
    ) as err:
        env.unwrapped.step(action)
    assert repr(action) in str(err.value) and "\n" not in str(err.value)


def test_reset_draws_episodes_with_its_seed_or_takes_the_one_asked_for(env):
    first = [env.reset(seed=seed)[1]["episode_id"] for seed in range(10)]
    assert first == [env.reset(seed=seed)[1]["episode_id"] for seed in range(10)]
    assert len(set(first)) > 1
    obs, info = env.reset(options={"episode_id": 5})
    assert info["episode_id"] == 5
    with pytest.raises(ValueError, match="is not one of this env's"):
        env.reset(options={"episode_id": -1})


def test_category_and_split_restrict_the_episodes(scene_bank):
    category, rest = scene_bank.plan_names[int(scene_bank.episode_plan()[-1])].split("/")
    split = rest.rsplit("-", 1)[0]
    env = gym.make(ENV_ID, bank=scene_bank, category=category, split=split)
    poses = [env.reset(seed=seed)[1]["pose"] for seed in range(30)]
    names = {scene_bank.plan_names[plan] for plan in scene_bank.pose_plan[poses]}
    assert all(name.startswith(f"{category}/{split}-") for name in names)


def test_an_empty_episode_set_is_a_clear_error(scene_bank):
    absent = next(name for i, name in enumerate(CATEGORIES) if i not in scene_bank.plan_category)
    with pytest.raises(
        ValueError, match=f"no episodes for categories=\\['{absent}'\\], split=test"
    ):
        gym.make(ENV_ID, bank=scene_bank, category=absent, split="test")


def test_dataset_is_read_with_the_scene_bank_loader(monkeypatch, scene_bank):
    calls = []

    def load_bank(dataset, categories=None, splits=None, images=True):
        calls.append((dataset, categories, splits, images))
        return scene_bank

    monkeypatch.setattr("activeview.data.load_bank", load_bank, raising=False)
    gym.make(ENV_ID, dataset="data/tiny", category="bathroom", split="test")
    assert calls == [("data/tiny", ["bathroom"], ["test"], True)]


def test_exactly_one_of_dataset_and_bank_is_needed(scene_bank):
    with pytest.raises(ValueError, match="exactly one of dataset="):
        gym.make(ENV_ID)
    with pytest.raises(ValueError, match="exactly one of dataset="):
        gym.make(ENV_ID, dataset="data/tiny", bank=scene_bank)


def test_without_images_the_observation_is_the_target_alone(scene_bank):
    env = gym.make(ENV_ID, bank=scene_bank, images=False)
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"target"} and obs in env.observation_space


def test_render_returns_the_current_rgb_view(scene_bank):
    env = gym.make(ENV_ID, bank=scene_bank, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(env.render(), obs["rgb"])
    no_images = dataclasses.replace(scene_bank, rgb=None, depth=None)
    with pytest.raises(ValueError, match="render_mode 'rgb_array' is not available"):
        gym.make(ENV_ID, bank=no_images, images=False, render_mode="rgb_array")


def test_importing_the_package_registers_the_env_without_loading_the_heavy_stack():
    # A fresh interpreter: this test session has imported activeview.envs already.
    code = (
        "import sys, gymnasium, activeview\n"
        "spec = gymnasium.spec('activeview/ActiveObjectDetection-v0')\n"
        "print(spec.entry_point, spec.vector_entry_point)\n"
        "print(sorted(m for m in ('torch', 'lightning', 'mlflow', 'activeview.envs')"
        " if m in sys.modules))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.splitlines()
    assert out == [
        "activeview.envs.active_detection:ActiveObjectDetectionEnv "
        "activeview.envs.vector:ActiveObjectDetectionVectorEnv",
        "[]",
    ]


@pytest.mark.parametrize("images", [True, False])
def test_standard_wrappers_and_the_env_checker_accept_the_env(scene_bank, images):
    env = gym.make(ENV_ID, bank=scene_bank, images=images)
    env = gym.wrappers.FlattenObservation(env)
    env = gym.wrappers.TimeLimit(env, max_episode_steps=4)
    env = gym.wrappers.RecordEpisodeStatistics(env)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # Checking through wrappers is the point here; the checker warns that it is wrapped.
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version")
        check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=0)
    assert obs in env.observation_space and obs.ndim == 1 and "episode_id" in info
    rewards, truncated = [], False
    while not truncated:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert obs in env.observation_space and not terminated
        rewards.append(reward)
    assert info["episode"]["l"] == 4 == len(rewards)
    assert info["episode"]["r"] == pytest.approx(sum(rewards))
