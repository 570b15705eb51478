"""The interface every motion policy implements: it acts on whole batches of episodes."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from activeview.data.bank import SceneBank
from activeview.envs.batched import Info, Observation

Seed = int | np.random.SeedSequence


class Policy(Protocol):
    """A batched motion policy driven by :func:`activeview.evaluation.rollout`.

    ``reset`` is called once per batch, right after the env's reset, with the episodes' start
    poses and target slots (privileged policies read the bank; learned ones should not).
    ``act`` is then called at steps ``t = 0 .. horizon - 1`` with the batched env's latest
    observation and info and returns one action per episode, ``(B,) int64``.
    """

    def reset(
        self, bank: SceneBank, pose: np.ndarray, slot: np.ndarray, horizon: int, seed: Seed
    ) -> None: ...

    def act(self, obs: Observation, info: Info, t: int) -> np.ndarray: ...
