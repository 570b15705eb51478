"""The Oracle's dynamic programme: exact, optimal and an upper bound of every policy."""

import itertools

import numpy as np
import pytest

from activeview.envs import BatchedEnv
from activeview.evaluation import rollout
from activeview.policies import ExpertPolicy, OraclePolicy, RandomPolicy, solve_finite_horizon


def brute_force_returns(next_state, reward, start, horizon):
    """(S, A**horizon) return of every action sequence from every start state."""
    n_actions = next_state.shape[1]
    sequences = np.array(list(itertools.product(range(n_actions), repeat=horizon)))
    state = np.broadcast_to(start[:, None], (start.size, len(sequences))).copy()
    total = np.zeros(state.shape)
    for t in range(horizon):
        state = next_state[state, sequences[None, :, t]]
        total += reward[state]
    return total


@pytest.mark.parametrize("seed", range(5))
def test_dp_matches_brute_force_enumeration_on_a_tiny_graph(seed):
    rng = np.random.default_rng(seed)
    next_state = rng.integers(0, 6, size=(6, 3))
    reward = rng.random(6).round(1)  # rounding makes ties
    value, actions = solve_finite_horizon(next_state, reward, horizon=4)
    start = np.arange(6)
    np.testing.assert_allclose(value, brute_force_returns(next_state, reward, start, 4).max(1))

    state, achieved = start, np.zeros(6)
    for t in range(4):
        state = next_state[state, actions[t, state]]
        achieved += reward[state]
    np.testing.assert_allclose(achieved, value)


def test_dp_matches_brute_force_on_the_scene_bank(scene_bank):
    bank, ids = scene_bank, np.arange(0, len(scene_bank.episodes), 97)
    oracle = OraclePolicy()
    pose, slot = bank.episodes.pose[ids], bank.episodes.slot[ids]
    oracle.reset(bank, pose, slot, horizon=3, seed=0)
    best = [
        brute_force_returns(bank.next_pose, bank.reward[:, s], np.array([p]), 3).max()
        for p, s in zip(pose, slot, strict=True)
    ]
    np.testing.assert_allclose(oracle.value, best, rtol=1e-6)


def test_oracle_is_an_upper_bound_of_expert_and_random_on_every_episode(scene_bank):
    env = BatchedEnv(scene_bank, images=False)
    ids = np.arange(len(scene_bank.episodes))
    oracle = OraclePolicy()
    optimal = rollout(oracle, env, ids, seed=0).total_reward
    np.testing.assert_allclose(optimal, oracle.value, rtol=1e-6)
    for policy in (ExpertPolicy(), RandomPolicy()):
        returns = rollout(policy, env, ids, seed=0).total_reward
        assert np.all(optimal >= returns - 1e-6)


def test_ties_are_broken_deterministically_towards_stop():
    next_state = np.array([[1, 0, 0], [0, 1, 1]])
    value, actions = solve_finite_horizon(next_state, np.zeros(2), horizon=3)
    np.testing.assert_array_equal(value, [0.0, 0.0])
    np.testing.assert_array_equal(actions, np.full((3, 2), 2))


def test_the_oracle_plans_for_the_time_left():
    # State 0 offers 0.6 now (a trap: it stays there) or 1.0 after a detour of one step.
    next_state = np.array([[1, 2], [1, 1], [3, 3], [3, 3]])
    reward = np.array([0.0, 0.6, 0.0, 1.0])
    value, actions = solve_finite_horizon(next_state, reward, horizon=3)
    assert value[0] == pytest.approx(2.0)
    assert actions[0, 0] == 1  # three steps left: the detour pays off
    assert actions[2, 0] == 0  # one step left: take 0.6 now
