"""The paper's heuristic baselines: Random and the Expert that faces the target and walks to it."""

from __future__ import annotations

import numpy as np

from activeview.data.bank import SceneBank
from activeview.envs.batched import Info, Observation
from activeview.policies.base import Seed
from activeview.world.catalog import N_ACTIONS, Action

DEFAULT_STOP_DISTANCE = 1.5  # metres


class RandomPolicy:
    """Draws every action uniformly from all seven, Stop included."""

    def __init__(self) -> None:
        self._rng: np.random.Generator | None = None

    def reset(
        self, bank: SceneBank, pose: np.ndarray, slot: np.ndarray, horizon: int, seed: Seed
    ) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, obs: Observation, info: Info, t: int) -> np.ndarray:
        if self._rng is None:
            raise RuntimeError("call reset() before act()")
        return self._rng.integers(0, N_ACTIONS, size=info["pose"].shape, dtype=np.int64)


def expert_actions(
    bank: SceneBank, pose: np.ndarray, target_xy: np.ndarray, stop_distance: float
) -> np.ndarray:
    """Rotate towards the target until it lies within half a heading step of the view axis,
    then MoveAhead while farther than ``stop_distance``, then Stop.

    The expert knows the target's true position but not the obstacles: a blocked MoveAhead
    simply fails again, which is how it gets stuck behind furniture.
    """
    offset = target_xy - bank.pose_xy[pose]
    heading_step = 2.0 * np.pi / bank.n_headings
    bearing = np.arctan2(offset[:, 1], offset[:, 0]) - bank.pose_heading[pose] * heading_step
    bearing = (bearing + np.pi) % (2.0 * np.pi) - np.pi  # relative to the view axis, in [-pi, pi)
    far = np.hypot(offset[:, 0], offset[:, 1]) > stop_distance
    actions = np.where(far, Action.MOVE_AHEAD, Action.STOP)
    # Headings grow counter-clockwise, so a target at a positive bearing is to the left.
    actions = np.where(bearing > heading_step / 2, Action.ROTATE_LEFT, actions)
    actions = np.where(bearing < -heading_step / 2, Action.ROTATE_RIGHT, actions)
    return actions.astype(np.int64)


class ExpertPolicy:
    """:func:`expert_actions` for a batch of episodes, using each target's true position."""

    def __init__(self, stop_distance: float = DEFAULT_STOP_DISTANCE) -> None:
        self.stop_distance = stop_distance
        self._bank: SceneBank | None = None
        self._target_xy = np.zeros((0, 2))

    def reset(
        self, bank: SceneBank, pose: np.ndarray, slot: np.ndarray, horizon: int, seed: Seed
    ) -> None:
        self._bank = bank
        self._target_xy = bank.object_xyz[bank.pose_plan[pose], slot, :2].astype(np.float64)

    def act(self, obs: Observation, info: Info, t: int) -> np.ndarray:
        if self._bank is None:
            raise RuntimeError("call reset() before act()")
        return expert_actions(self._bank, info["pose"], self._target_xy, self.stop_distance)
