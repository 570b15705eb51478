"""A privileged teacher for the training plans: the Oracle's action values at any visited state.

Beyond the paper ("Learning by Cheating", DAgger): the Oracle solves every training target's
pose graph exactly, so any state a trajectory visits, the Expert's offline ones and the
student's own online rollouts alike, can be labelled with ``Q*_t(s, .)``. The DT is then
trained towards ``softmax(Q* / temperature)`` instead of (or mixed with) the action the
behaviour policy took. The teacher sees the whole floor plan, the student only its views: the
soft labels leave it the actions that are nearly as good, not only the one the map prefers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from activeview.data.bank import SceneBank
from activeview.policies.oracle import finite_horizon_q, target_graph

TEACHERS = ("oracle",)


@dataclass(frozen=True)
class OracleTeacher:
    """``Q*_t(s, a)`` of every (plan, slot) target of a set of episodes, for ``horizon`` steps."""

    q: np.ndarray  # (T, N, A) float32 over the targets' concatenated pose graphs
    target: np.ndarray  # (n_plans, n_slots) int64: target index of (plan, slot), -1 if absent
    pose_shift: np.ndarray  # (n_targets,) int64: state index minus global pose index
    pose_plan: np.ndarray  # (P,) int64: floor plan of every global pose

    @property
    def horizon(self) -> int:
        return int(self.q.shape[0])

    def action_values(self, pose: np.ndarray, slot: np.ndarray, step: np.ndarray) -> np.ndarray:
        """(M, A) float32 ``Q*_step(pose, .)`` for the target ``slot`` of each pose's plan."""
        target = self.target[self.pose_plan[pose], slot]
        if (target < 0).any():
            raise ValueError(
                "the teacher has no values for some of these targets: it covers the targets "
                "of the episodes it was built from (the training episodes)"
            )
        return self.q[step, pose + self.pose_shift[target]]


def oracle_teacher(bank: SceneBank, episode_ids: np.ndarray, horizon: int) -> OracleTeacher:
    """The teacher of every target of ``episode_ids``: one backward induction over all of them."""
    plan = bank.pose_plan[bank.episodes.pose[episode_ids]].astype(np.int64)
    slot = bank.episodes.slot[episode_ids].astype(np.int64)
    pairs = np.unique(np.stack([plan, slot], axis=1), axis=0)
    graph = target_graph(bank, pairs[:, 0], pairs[:, 1])
    target = np.full((bank.n_plans, bank.n_slots), -1, dtype=np.int64)
    target[pairs[:, 0], pairs[:, 1]] = np.arange(len(pairs))
    return OracleTeacher(
        q=finite_horizon_q(graph.next_state, graph.reward, horizon).astype(np.float32),
        target=target,
        pose_shift=graph.pose_shift,
        pose_plan=bank.pose_plan.astype(np.int64),
    )
