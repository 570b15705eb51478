"""Epsilon-noisy behaviour policies: the spread of returns a return-conditioned DT needs."""

import numpy as np
import pytest

from activeview.envs.batched import BatchedEnv
from activeview.envs.episodes import select_episodes
from activeview.evaluation.rollout import rollout
from activeview.policies import make_policy
from activeview.policies.noisy import NoisyPolicy


def actions(bank, policy, seed: int = 0) -> np.ndarray:
    ids = select_episodes(bank, split="test")[:64]
    env = BatchedEnv(bank, horizon=10, images=False)
    return rollout(policy, env, ids, np.random.SeedSequence(seed)).action


def test_no_noise_is_the_policy_itself(scene_bank):
    np.testing.assert_array_equal(
        actions(scene_bank, NoisyPolicy(make_policy("expert"), 0.0)),
        actions(scene_bank, make_policy("expert")),
    )


def test_full_noise_changes_about_six_sevenths_of_half_the_actions(scene_bank):
    # epsilon ~ U[0, 1]: half the steps on average are random, 6/7 of those differ.
    expert = actions(scene_bank, make_policy("expert"))
    noisy = actions(scene_bank, NoisyPolicy(make_policy("expert"), 1.0))
    assert 0.3 < (noisy != expert).mean() < 0.6
    np.testing.assert_array_equal(
        noisy, actions(scene_bank, NoisyPolicy(make_policy("expert"), 1.0))
    )


def test_an_epsilon_outside_zero_one_is_refused():
    with pytest.raises(ValueError, match=r"the action noise must lie in \[0, 1\]"):
        NoisyPolicy(make_policy("expert"), 1.5)
