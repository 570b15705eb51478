"""Stable-Baselines3 as a user would run it: PPO trained on the env and on the vector env, then
evaluated by activeview's own evaluation through a batched-policy adapter."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.vector import AutoresetMode
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

from activeview.data import load_bank
from activeview.envs import ENV_ID, BatchedEnv
from activeview.evaluation.evaluate import evaluate_policy
from activeview.evaluation.rollout import rollout

HORIZON = 10
PPO_ARGS = {"n_steps": 128, "batch_size": 64, "n_epochs": 2, "seed": 0, "device": "cpu"}


class SB3VecEnv(VecEnv):
    """SB3's VecEnv interface over a gymnasium vector env with ``SAME_STEP`` autoreset, whose
    ``info["final_obs"]`` is SB3's ``terminal_observation``."""

    def __init__(self, env: gym.vector.VectorEnv) -> None:
        if env.metadata["autoreset_mode"] is not AutoresetMode.SAME_STEP:
            raise ValueError("SB3 autoresets in the same step: make the env with SAME_STEP")
        self.env = env
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
        self._actions = np.zeros(env.num_envs, dtype=np.int64)

    def reset(self) -> dict[str, np.ndarray]:
        obs, _ = self.env.reset(seed=self._seeds[0])  # one seed draws every sub-env's episode
        self._reset_seeds()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.int64)

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.env.step(self._actions)
        done = terminated | truncated
        infos: list[dict[str, Any]] = [
            {"TimeLimit.truncated": bool(truncated[i] and not terminated[i])}
            for i in range(self.num_envs)
        ]
        for i in np.flatnonzero(done):
            infos[i]["terminal_observation"] = info["final_obs"][i]
        return obs, reward, done, infos

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.env, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.env, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        return [getattr(self.env, method_name)(*args, **kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


class SB3Policy:
    """activeview's batched :class:`~activeview.policies.base.Policy` over an SB3 model."""

    def __init__(self, model: PPO) -> None:
        self.model = model

    def reset(self, bank, pose, slot, horizon, seed) -> None:
        pass  # a Markov policy: nothing to remember between steps

    def act(self, obs, info, t) -> np.ndarray:
        observed = {key: obs[key] for key in self.model.observation_space.spaces}
        action, _ = self.model.predict(observed, deterministic=True)
        return action.astype(np.int64)


@pytest.fixture(autouse=True)
def one_torch_thread():
    # SB3's networks are small: more threads cost more than they save (30x on a busy machine).
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def test_bank(tiny_dataset):
    return load_bank(tiny_dataset, splits=["test"], images=True)


def make_env(dataset, images=False):
    return gym.make(ENV_ID, dataset=str(dataset), split="train", images=images)


def make_vec_env(dataset, n, images=False):
    vector = gym.make_vec(
        ENV_ID,
        num_envs=n,
        vectorization_mode="vector_entry_point",
        dataset=str(dataset),
        split="train",
        images=images,
        autoreset_mode="SameStep",
    )
    return VecMonitor(SB3VecEnv(vector))


def check_evaluation(model: PPO, bank, images=False) -> None:
    """activeview's evaluation of the model is its own rollout, step for step."""
    policy = SB3Policy(model)
    report = evaluate_policy(bank, policy, "ppo", "test", episodes=16, seed=0, images=images)
    assert report.policy == "ppo" and report.overall.episodes == 16
    ids = np.arange(len(bank.episodes))[:4]
    records = rollout(policy, BatchedEnv(bank, images=images), ids, 0)
    single = gym.make(ENV_ID, bank=bank, images=images)
    for episode, expected in zip(ids, records.total_reward, strict=True):
        obs, _ = single.reset(options={"episode_id": int(episode)})
        total = 0.0
        for _ in range(HORIZON):
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, *_ = single.step(int(action))
            total += reward
        assert total == pytest.approx(expected)


def check_trained(model: PPO, steps: int) -> None:
    assert model.num_timesteps >= steps
    # SB3's episode records (Monitor's info["episode"]): they crashed on the env's old key.
    episodes = list(model.ep_info_buffer)
    assert episodes and all(e["l"] == HORIZON and 0 <= e["r"] <= HORIZON for e in episodes)


def test_ppo_trains_on_the_env_and_is_evaluated_by_activeview(tiny_dataset, test_bank):
    model = PPO("MultiInputPolicy", make_env(tiny_dataset), **PPO_ARGS)
    model.learn(total_timesteps=4096)
    check_trained(model, 4096)
    check_evaluation(model, test_bank)


def test_ppo_trains_on_the_vector_env_and_is_evaluated_by_activeview(tiny_dataset, test_bank):
    model = PPO("MultiInputPolicy", make_vec_env(tiny_dataset, 16), **PPO_ARGS)
    model.learn(total_timesteps=4096)
    check_trained(model, 4096)
    check_evaluation(model, test_bank)


@pytest.mark.slow
def test_ppo_trains_on_the_image_observations_of_the_vector_env(tiny_dataset, test_bank):
    # MultiInputPolicy: SB3's CNN over rgb, depth and target flattened beside it.
    model = PPO("MultiInputPolicy", make_vec_env(tiny_dataset, 16, images=True), **PPO_ARGS)
    model.learn(total_timesteps=4096)
    check_trained(model, 4096)
    check_evaluation(model, test_bank, images=True)
