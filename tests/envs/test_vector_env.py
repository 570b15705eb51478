"""The gymnasium vector env made by ``gymnasium.make_vec(..., "vector_entry_point")``."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from activeview.envs import ENV_ID, ActiveObjectDetectionVectorEnv, BatchedEnv
from activeview.envs.batched import TARGET_FIELDS

N = 6
T = 4


def make_vec(bank, **kwargs):
    kwargs = {"horizon": T, **kwargs}
    return gym.make_vec(
        ENV_ID, num_envs=N, vectorization_mode="vector_entry_point", bank=bank, **kwargs
    )


def steps(env, actions):
    return [env.step(a) for a in actions]


@pytest.mark.parametrize("images", [True, False])
def test_make_vec_builds_one_vector_env_with_batched_spaces_and_a_declared_autoreset(
    scene_bank, images
):
    env = make_vec(scene_bank, images=images)
    single = gym.make(ENV_ID, bank=scene_bank, images=images)
    assert isinstance(env, VectorEnv) and isinstance(env.unwrapped, ActiveObjectDetectionVectorEnv)
    assert env.unwrapped.bank is scene_bank and env.spec.id == ENV_ID
    assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert env.single_observation_space == single.observation_space
    assert env.single_action_space == single.action_space
    assert env.observation_space == batch_space(single.observation_space, N)
    assert env.action_space == gym.spaces.MultiDiscrete([7] * N)
    assert env.observation_space["target"].shape == (N, len(TARGET_FIELDS))


def test_make_vec_loads_the_dataset_once_with_the_scene_bank_loader(monkeypatch, scene_bank):
    calls = []

    def load_bank(dataset, categories=None, splits=None, images=True):
        calls.append((dataset, categories, splits, images))
        return scene_bank

    monkeypatch.setattr("activeview.data.load_bank", load_bank, raising=False)
    env = gym.make_vec(
        ENV_ID,
        num_envs=N,
        vectorization_mode="vector_entry_point",
        dataset="data/tiny",
        category="bathroom",
        split="test",
    )
    assert calls == [("data/tiny", ["bathroom"], ["test"], True)]
    _, info = env.reset(seed=0)
    names = np.array(scene_bank.plan_names)[scene_bank.pose_plan[info["pose"]]]
    assert all(name.startswith("bathroom/test-") for name in names)


def test_reset_and_step_return_batched_data_in_the_spaces(scene_bank):
    env = make_vec(scene_bank)
    obs, info = env.reset(seed=0)
    assert obs in env.observation_space
    for _ in range(T):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert obs in env.observation_space
        assert reward.shape == terminated.shape == truncated.shape == (N,)
        assert reward.dtype == np.float32 and terminated.dtype == truncated.dtype == bool
        assert ((reward >= 0.0) & (reward <= 1.0)).all()
        for key in ("episode_id", "pose", "slot", "hit", "matched_detections"):
            assert info[key].shape == (N,) and info[f"_{key}"].all()
    assert truncated.all() and not terminated.any()


def test_each_sub_env_is_the_single_env_on_the_same_episode(scene_bank):
    env = make_vec(scene_bank)
    single = gym.make(ENV_ID, bank=scene_bank, horizon=T)
    ids = np.arange(N) * 3
    actions = np.random.default_rng(0).integers(0, 7, size=(T, N))
    obs, info = env.reset(options={"episode_id": ids})
    trajectory = [(obs, None, info)] + [(o, r, i) for o, r, _, _, i in steps(env, actions)]
    for e, episode in enumerate(ids):
        s_obs, s_info = single.reset(options={"episode_id": int(episode)})
        expected = [(s_obs, None, s_info)]
        expected += [(o, r, i) for o, r, _, _, i in steps(single, actions[:, e])]
        for (obs, reward, info), (s_obs, s_reward, s_info) in zip(
            trajectory, expected, strict=True
        ):
            assert data_equivalence({k: v[e] for k, v in obs.items()}, s_obs, exact=True)
            assert reward is None or reward[e] == s_reward
            assert {key: info[key][e].tolist() for key in s_info} == s_info


def test_next_step_autoreset_starts_new_episodes_and_ignores_that_steps_actions(scene_bank):
    env, twin = make_vec(scene_bank), make_vec(scene_bank)
    for e in (env, twin):
        e.reset(seed=1)
    actions = np.random.default_rng(1).integers(0, 7, size=(T, N))
    *_, (last_obs, _, _, truncated, _) = steps(env, actions)
    steps(twin, actions)
    assert truncated.all()
    obs, reward, terminated, truncated, info = env.step(np.zeros(N, dtype=np.int64))
    assert not (terminated.any() or truncated.any()) and not reward.any()
    first, _ = BatchedEnv(scene_bank, horizon=T).reset(info["episode_id"])
    assert data_equivalence(obs, first, exact=True)
    assert data_equivalence(twin.step(np.full(N, 6)), (obs, reward, terminated, truncated, info))
    assert not data_equivalence(obs, last_obs)


def test_same_step_autoreset_returns_the_final_observation_in_info(scene_bank):
    next_step, same_step = make_vec(scene_bank), make_vec(scene_bank, autoreset_mode="SameStep")
    assert same_step.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    for e in (next_step, same_step):
        e.reset(seed=2)
    actions = np.random.default_rng(2).integers(0, 7, size=(T, N))
    *_, (last_obs, last_reward, _, _, last_info) = steps(next_step, actions)
    *_, (obs, reward, _, truncated, info) = steps(same_step, actions)
    assert truncated.all() and info["_final_obs"].all() and info["_final_info"].all()
    np.testing.assert_array_equal(reward, last_reward)
    for e in range(N):
        assert data_equivalence(info["final_obs"][e], {k: v[e] for k, v in last_obs.items()})
    assert data_equivalence(info["final_info"], last_info)
    reset_obs, reset_reward, *_, reset_info = next_step.step(actions[0])
    assert data_equivalence(obs, reset_obs, exact=True)
    np.testing.assert_array_equal(info["episode_id"], reset_info["episode_id"])


def test_a_seed_fixes_every_episode_drawn_including_the_autoresets(scene_bank):
    def run(seed):
        env = make_vec(scene_bank)
        actions = np.random.default_rng(0).integers(0, 7, size=(3 * (T + 1), N))
        return [env.reset(seed=seed)] + steps(env, actions)

    assert data_equivalence(run(7), run(7), exact=True)
    other = run(8)
    assert not np.array_equal(run(7)[0][1]["episode_id"], other[0][1]["episode_id"])


@pytest.mark.parametrize("mode", ["NextStep", "SameStep"])
def test_gymnasiums_vector_episode_statistics_follow_the_autoreset(scene_bank, mode):
    env = gym.wrappers.vector.RecordEpisodeStatistics(make_vec(scene_bank, autoreset_mode=mode))
    env.reset(seed=0)
    for episode in range(2):
        if episode and mode == "NextStep":
            env.step(env.action_space.sample())  # the autoreset step counts for no episode
        returns = np.zeros(N)
        for _ in range(T):
            _, reward, _, _, info = env.step(env.action_space.sample())
            returns += reward
        assert info["_episode"].all()
        np.testing.assert_allclose(info["episode"]["r"], returns, rtol=1e-6)
        np.testing.assert_array_equal(info["episode"]["l"], np.full(N, T))


def test_bad_arguments_are_one_line_errors(scene_bank):
    with pytest.raises(ValueError, match="num_envs must be at least 1"):
        ActiveObjectDetectionVectorEnv(0, bank=scene_bank)
    with pytest.raises(ValueError, match="autoreset_mode 'Disabled' is not supported"):
        ActiveObjectDetectionVectorEnv(2, bank=scene_bank, autoreset_mode="Disabled")
    env = ActiveObjectDetectionVectorEnv(2, bank=scene_bank)
    with pytest.raises(ValueError, match=r"must hold 2 episode ids, one per sub-env"):
        env.reset(options={"episode_id": np.arange(3)})
    with pytest.raises(ValueError, match="episode_id -1 is not one of this env's"):
        env.reset(options={"episode_id": np.array([0, -1])})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="expected 2 actions, one per episode"):
        env.step(np.zeros(3, dtype=np.int64))
