"""The Oracle: exact optimal returns and actions for horizon T by dynamic programming.

The state of an episode is (pose, target): the pose graph of a floor plan is unrolled once per
target object needed, all such copies are concatenated into one graph, and backward induction
``Q_t(s, a) = r(next(s, a)) + V_{t+1}(next(s, a))`` runs over every state at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from activeview.data.bank import SceneBank
from activeview.envs.batched import Info, Observation
from activeview.policies.base import Seed


def solve_finite_horizon(
    next_state: np.ndarray, reward: np.ndarray, horizon: int
) -> tuple[np.ndarray, np.ndarray]:
    """Optimal return ``(N,)`` from every state and optimal actions ``(horizon, N)`` int8.

    ``next_state (N, A)`` is the state each action reaches and ``reward (N,)`` is collected on
    arriving at a state. ``actions[t, s]`` is optimal at step ``t`` (``horizon - t`` steps
    left). Ties go to the highest action index, so Stop wins over any move that reaches an
    equally good outcome.
    """
    n_states, n_actions = next_state.shape
    reward = reward.astype(np.float64)
    value = np.zeros(n_states)  # V_{t+1}, starting from V_T = 0
    actions = np.zeros((horizon, n_states), dtype=np.int8)
    for t in range(horizon - 1, -1, -1):
        q = action_values(next_state, reward, value)
        actions[t] = n_actions - 1 - q[:, ::-1].argmax(axis=1)
        value = q.max(axis=1)
    return value, actions


def optimal_values(next_state: np.ndarray, reward: np.ndarray, horizon: int) -> np.ndarray:
    """``(horizon + 1, N)`` float64 optimal returns ``V*_t`` from every state with
    ``horizon - t`` steps left (``V*_horizon = 0``), for :func:`action_values` at any step."""
    reward = reward.astype(np.float64)
    value = np.zeros((horizon + 1, next_state.shape[0]))
    for t in range(horizon - 1, -1, -1):
        value[t] = action_values(next_state, reward, value[t + 1]).max(axis=1)
    return value


def action_values(next_state: np.ndarray, reward: np.ndarray, value_next: np.ndarray) -> np.ndarray:
    """``Q(s, a) = reward[next(s, a)] + value_next[next(s, a)]`` for ``next_state (..., A)``:
    every state's rows, or only the visited ones'."""
    return (reward + value_next)[next_state]


@dataclass(frozen=True)
class TargetGraph:
    """The pose graphs of K (plan, slot) targets, concatenated: state = pose + ``pose_shift``."""

    next_state: np.ndarray  # (N, 7) int64
    reward: np.ndarray  # (N,) float32, the target's reward at each state's pose
    pose_shift: np.ndarray  # (K,) int64: state index minus global pose index, per target


def target_graph(bank: SceneBank, plan: np.ndarray, slot: np.ndarray) -> TargetGraph:
    """Unroll each floor plan ``plan[k]``'s poses for its target ``slot[k]`` (K distinct pairs)."""
    first_pose = bank.pose_offset[plan]
    n_poses = bank.pose_offset[plan + 1] - first_pose
    first_state = np.cumsum(n_poses) - n_poses
    pose_shift = first_state - first_pose
    target = np.repeat(np.arange(plan.size), n_poses)
    pose = np.arange(n_poses.sum()) - pose_shift[target]
    return TargetGraph(
        next_state=bank.next_pose[pose].astype(np.int64) + pose_shift[target][:, None],
        reward=bank.reward[pose, slot[target]],
        pose_shift=pose_shift,
    )


class OraclePolicy:
    """Acts optimally for the batch's targets; ``value`` holds each episode's optimal return.

    It sees the whole bank (every pose's future reward), so it is an upper bound, not a
    baseline: no policy acting on observations can collect more.
    """

    def __init__(self) -> None:
        self.value = np.zeros(0)
        self._actions = np.zeros((0, 0), dtype=np.int8)
        self._pose_shift = np.zeros(0, dtype=np.int64)

    def reset(
        self, bank: SceneBank, pose: np.ndarray, slot: np.ndarray, horizon: int, seed: Seed
    ) -> None:
        pairs, target = np.unique(
            np.stack([bank.pose_plan[pose], slot], axis=1).astype(np.int64),
            axis=0,
            return_inverse=True,
        )
        graph = target_graph(bank, pairs[:, 0], pairs[:, 1])
        value, self._actions = solve_finite_horizon(graph.next_state, graph.reward, horizon)
        self._pose_shift = graph.pose_shift[target.reshape(-1)]
        self.value = value[pose + self._pose_shift]

    def act(self, obs: Observation, info: Info, t: int) -> np.ndarray:
        if t >= self._actions.shape[0]:
            raise RuntimeError(f"step {t} is past the horizon the oracle was reset for")
        return self._actions[t, info["pose"] + self._pose_shift].astype(np.int64)
