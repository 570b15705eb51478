"""The Oracle as a teacher: exact action values at the states training windows visit."""

import numpy as np
import pytest
import torch

from activeview.envs.batched import BatchedEnv
from activeview.envs.episodes import select_episodes
from activeview.evaluation.diagnostics import OracleValues
from activeview.evaluation.rollout import rollout
from activeview.policies import OraclePolicy, make_policy
from activeview.training.buffer import Trajectories, trajectory_weights
from activeview.training.windows import gather_batch, sample_windows

T = 10


@pytest.fixture(scope="module")
def episodes(scene_bank) -> np.ndarray:
    return select_episodes(scene_bank, split="test")[:30]


def rollouts(bank, policy, ids) -> Trajectories:
    env = BatchedEnv(bank, horizon=T, images=False)
    return Trajectories.from_rollout(rollout(policy, env, ids, np.random.SeedSequence(1)), bank)


def test_the_oracles_actions_are_greedy_in_the_teachers_values_and_its_return_their_max(
    scene_bank, episodes
):
    teacher = OracleValues.build(scene_bank, episodes, T)
    oracle = rollouts(scene_bank, OraclePolicy(), episodes)
    step = np.tile(np.arange(T), len(oracle))
    pose = oracle.pose[:, :T].reshape(-1)
    values = teacher.action_values(np.repeat(oracle.episode, T), pose, step)
    chosen = values[np.arange(values.shape[0]), oracle.action.reshape(-1)]
    np.testing.assert_allclose(chosen, values.max(axis=1))
    start_value = values.reshape(len(oracle), T, -1)[:, 0].max(axis=1)
    np.testing.assert_allclose(start_value, oracle.returns, rtol=1e-5)


def test_the_teachers_values_of_a_random_walk_bound_its_return_to_go(scene_bank, episodes):
    teacher = OracleValues.build(scene_bank, episodes, T)
    walk = rollouts(scene_bank, make_policy("random"), episodes)
    step = np.tile(np.arange(T), len(walk))
    values = teacher.action_values(
        np.repeat(walk.episode, T), walk.pose[:, :T].reshape(-1), step
    ).reshape(len(walk), T, -1)
    taken = np.take_along_axis(values, walk.action[..., None], axis=2)[..., 0]
    assert (taken >= walk.rtg - 1e-5).all()  # Q* of the action taken >= what followed it


def test_episodes_outside_the_teachers_are_refused(scene_bank, episodes):
    teacher = OracleValues.build(scene_bank, episodes[:1], T)
    other = episodes[1:2]
    with pytest.raises(ValueError, match="covers the episodes it was built from"):
        teacher.action_values(other, scene_bank.episodes.pose[other], np.zeros(1, int))


def test_windows_carry_the_teachers_values_at_their_real_steps(scene_bank, episodes):
    teacher = OracleValues.build(scene_bank, episodes, T)
    walk = rollouts(scene_bank, make_policy("random"), episodes)
    weights = trajectory_weights(walk.reward, "uniform", 0.0)
    traj, start = sample_windows(np.random.default_rng(0), weights, 16, 4, T, "all")
    batch = gather_batch(scene_bank, walk, traj, start, 4, ("target",), 10.0, teacher)
    assert batch["teacher_q"].shape == (16, 4, 7) and batch["teacher_q"].dtype == torch.float32
    assert (batch["teacher_q"][~batch["mask"]] == 0).all()
    b, j = np.argwhere(batch["mask"].numpy())[-1]
    step = int(batch["timestep"][b, j])
    expected = teacher.action_values(
        walk.episode[traj[b] : traj[b] + 1], walk.pose[traj[b], step : step + 1], np.array([step])
    )
    np.testing.assert_array_equal(batch["teacher_q"][b, j].numpy(), expected[0])
