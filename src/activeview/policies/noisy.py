"""Epsilon-noisy behaviour: a policy whose actions are sometimes replaced by random ones."""

from __future__ import annotations

import numpy as np

from activeview.data.bank import SceneBank
from activeview.envs.batched import Info, Observation
from activeview.policies.base import Policy, Seed
from activeview.world.catalog import N_ACTIONS


class NoisyPolicy:
    """``policy`` with each step's action replaced, with probability epsilon, by a uniform one.

    Every episode draws its own epsilon uniform in ``[0, max_epsilon]`` at reset, so a buffer of
    such rollouts reaches a spread of returns from the same kind of start: what a return-
    conditioned policy needs to learn what its return-to-go means.
    """

    def __init__(self, policy: Policy, max_epsilon: float) -> None:
        if not 0.0 <= max_epsilon <= 1.0:
            raise ValueError(f"the action noise must lie in [0, 1], got {max_epsilon}")
        self.policy = policy
        self.max_epsilon = max_epsilon
        self._rng: np.random.Generator | None = None
        self._epsilon = np.zeros(0)

    def reset(
        self, bank: SceneBank, pose: np.ndarray, slot: np.ndarray, horizon: int, seed: Seed
    ) -> None:
        sequence = np.random.SeedSequence(seed) if isinstance(seed, int) else seed
        inner, own = sequence.spawn(2)
        self.policy.reset(bank, pose, slot, horizon, inner)
        self._rng = np.random.default_rng(own)
        self._epsilon = self._rng.uniform(0.0, self.max_epsilon, size=pose.shape)

    def act(self, obs: Observation, info: Info, t: int) -> np.ndarray:
        if self._rng is None:
            raise RuntimeError("call reset() before act()")
        actions = self.policy.act(obs, info, t)
        noisy = self._rng.random(actions.shape) < self._epsilon
        random = self._rng.integers(0, N_ACTIONS, size=actions.shape, dtype=np.int64)
        return np.where(noisy, random, actions)
