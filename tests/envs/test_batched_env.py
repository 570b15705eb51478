"""The batched environment, and its step-for-step agreement with the gymnasium one."""

import dataclasses

import numpy as np
import pytest

from activeview.envs import BatchedEnv, select_episodes
from activeview.envs.active_detection import ActiveObjectDetectionEnv
from activeview.world.catalog import CATEGORIES, N_ACTIONS


def test_single_env_matches_the_batched_one_step_for_step(scene_bank):
    rng = np.random.default_rng(0)
    ids = rng.choice(
        len(scene_bank.episodes), size=min(64, len(scene_bank.episodes)), replace=False
    )
    actions = rng.integers(0, N_ACTIONS, size=(ids.size, 10))
    batched = BatchedEnv(scene_bank, horizon=10)
    single = ActiveObjectDetectionEnv(bank=scene_bank, horizon=10)

    batch_obs, batch_info = batched.reset(ids)
    singles = [single_episode(single, episode, actions[i]) for i, episode in enumerate(ids)]
    steps = [(batch_obs, None, None, batch_info)]
    for t in range(10):
        obs, reward, _, truncated, info = batched.step(actions[:, t])
        steps.append((obs, reward, truncated, info))

    for i, trajectory in enumerate(singles):
        for (obs, reward, truncated, info), (s_obs, s_reward, s_truncated, s_info) in zip(
            steps, trajectory, strict=True
        ):
            for key in obs:
                np.testing.assert_array_equal(obs[key][i], s_obs[key])
            assert {key: value[i].tolist() for key, value in info.items()} == s_info
            if reward is not None:
                assert reward[i] == s_reward and truncated[i] == s_truncated


def single_episode(env, episode, actions):
    obs, info = env.reset(options={"episode_id": int(episode)})
    trajectory = [(obs, None, None, info)]
    for action in actions:
        obs, reward, _, truncated, info = env.step(action)
        trajectory.append((obs, reward, truncated, info))
    return trajectory


def test_a_step_collects_the_reward_and_detection_at_the_pose_reached(scene_bank):
    bank = scene_bank
    env = BatchedEnv(bank)
    ids = np.arange(len(bank.episodes))
    _, info = env.reset(ids)
    actions = np.arange(ids.size) % N_ACTIONS
    obs, reward, terminated, truncated, info = env.step(actions)

    pose, slot = bank.next_pose[bank.episodes.pose, actions], bank.episodes.slot
    np.testing.assert_array_equal(info["pose"], pose)
    np.testing.assert_array_equal(reward, bank.reward[pose, slot])
    np.testing.assert_array_equal(obs["target"][:, :4], bank.target_box[pose, slot])
    np.testing.assert_array_equal(obs["target"][:, 4], bank.reward[pose, slot])
    np.testing.assert_array_equal(obs["target"][:, 5:], bank.gt_box[pose, slot])
    np.testing.assert_array_equal(info["hit"], bank.matched_detections[pose, slot] > 0)
    np.testing.assert_array_equal(obs["rgb"], bank.rgb[pose])
    assert not terminated.any() and not truncated.any()


def test_depth_is_float32_metres_clipped_to_the_max_depth(scene_bank):
    ids = np.arange(min(32, len(scene_bank.episodes)))
    depth = scene_bank.depth[scene_bank.episodes.pose[ids]].astype(np.float32)
    max_depth = float(np.median(depth))  # so that half of the readings are clipped
    obs, _ = BatchedEnv(scene_bank, max_depth=max_depth).reset(ids)
    assert obs["depth"].dtype == np.float32 and obs["depth"].shape[-1] == 1
    np.testing.assert_array_equal(obs["depth"][..., 0], np.minimum(depth, max_depth))


def test_episodes_truncate_together_at_the_horizon_and_then_need_a_reset(scene_bank):
    env = BatchedEnv(scene_bank, horizon=3)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(2, dtype=np.int64))
    env.reset(np.array([0, 1]))
    flags = [env.step(np.array([0, 6]))[2:4] for _ in range(3)]
    assert [bool(truncated.all()) for _, truncated in flags] == [False, False, True]
    assert not any(terminated.any() for terminated, _ in flags)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.array([0, 6]))


def test_without_images_only_the_target_is_observed(scene_bank):
    env = BatchedEnv(scene_bank, images=False)
    obs, _ = env.reset(np.arange(8))
    assert set(obs) == {"target"} == set(env.single_observation_space.spaces)
    no_images = dataclasses.replace(scene_bank, rgb=None, depth=None)
    assert set(BatchedEnv(no_images, images=False).reset(np.arange(8))[0]) == {"target"}
    with pytest.raises(ValueError, match="without images"):
        BatchedEnv(no_images)


@pytest.mark.parametrize(
    ("actions", "message"),
    [
        (np.array([0, 7]), r"invalid action 7: expected an integer in \[0, 6\]"),
        (np.array([0, -1]), r"invalid action -1"),
        (np.array([0.0, 1.0]), r"invalid actions of dtype float64"),
        (np.array([0, 1, 2]), r"expected 2 actions, one per episode"),
    ],
)
def test_invalid_actions_are_rejected(scene_bank, actions, message):
    env = BatchedEnv(scene_bank)
    env.reset(np.array([0, 1]))
    with pytest.raises(ValueError, match=message):
        env.step(actions)


def test_reset_rejects_unknown_episode_ids(scene_bank):
    env = BatchedEnv(scene_bank)
    with pytest.raises(ValueError, match="episode ids must lie in"):
        env.reset(np.array([len(scene_bank.episodes)]))
    with pytest.raises(ValueError, match="non-empty 1-D array"):
        env.reset(np.array([], dtype=np.int64))


def test_episodes_are_selected_by_category_and_split(scene_bank):
    bank = scene_bank
    names = np.array(bank.plan_names)[bank.episode_plan()]
    category, rest = names[-1].split("/")
    split = rest.rsplit("-", 1)[0]
    np.testing.assert_array_equal(
        select_episodes(bank, [category], split),
        np.flatnonzero(np.char.startswith(names, f"{category}/{split}-")),
    )
    np.testing.assert_array_equal(
        select_episodes(bank, split=split), np.flatnonzero(np.char.find(names, f"/{split}-") > 0)
    )
    assert select_episodes(bank).size == len(bank.episodes)
    absent = next(name for i, name in enumerate(CATEGORIES) if i not in bank.plan_category)
    with pytest.raises(ValueError, match=f"no episodes for categories=\\['{absent}'\\]"):
        select_episodes(bank, [absent])
    with pytest.raises(ValueError, match="unknown category"):
        select_episodes(bank, ["garage"])
