"""What a policy's rollouts say beyond its reward: against the Expert, the Oracle, and its target.

- The x-Expert ratio is a policy's mean return over the Expert's on the same episodes. Raw
  rewards do not compare across floor plans (some plans are easier), the ratio does, so the
  ratio on training plans minus the ratio on validation plans is the generalisation gap.
- The Oracle's values ``V*_t`` (backward induction over the targets' pose graphs) give each
  visited state's optimal actions: *agreement* is the share of steps whose action is among them
  (ties are compared by value, so any of several optimal actions agrees) and *regret* is the
  optimal return from the start pose minus the return collected.
- The RTG curve is a return-conditioned policy's reward as a function of its target return,
  with summaries of how much the target steers it and, since every target replays the same
  episodes, paired bootstrap intervals of each step between targets.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import stats

from activeview.data.bank import SceneBank
from activeview.envs.batched import BatchedEnv
from activeview.evaluation.rollout import Rollout, rollout, rollout_batches
from activeview.evaluation.statistics import Interval, interval_estimate, paired_difference
from activeview.policies.base import Policy
from activeview.policies.heuristic import ExpertPolicy
from activeview.policies.oracle import optimal_values, target_graph
from activeview.utils.errors import ConfigError

# Returns are sums of float32 rewards: values this close to the best are ties.
TIE_TOLERANCE = 1e-6
# Bootstrap replicates of the RTG curve's paired step intervals (seeded 0: a run logs the same).
RTG_BOOTSTRAP_REPS = 2000


def expert_returns(bank: SceneBank, episode_ids: np.ndarray, horizon: int) -> np.ndarray:
    """(E,) float64 returns of the Expert on ``episode_ids`` (it is deterministic: compute once)."""
    env = BatchedEnv(bank, horizon=horizon, images=False)
    return rollout(ExpertPolicy(), env, episode_ids, 0).total_reward


def x_expert(returns: np.ndarray, expert: np.ndarray) -> float:
    """Mean return over the Expert's mean return on the same episodes (NaN when the Expert's
    is not positive: no ratio exists)."""
    reference = float(np.mean(expert))
    return float(np.mean(returns)) / reference if reference > 0 else float("nan")


@dataclass(frozen=True)
class OracleValues:
    """The Oracle's optimal values on the (plan, slot) targets of a set of bank episodes.

    The state of bank episode ``e`` at pose ``p`` is ``p + pose_shift[e]``, for the episodes
    marked ``solved`` (the lookups refuse others).
    """

    next_state: np.ndarray  # (N, A) int64
    reward: np.ndarray  # (N,) float64, collected on arriving at a state
    value: np.ndarray  # (T + 1, N) float64, V*_t with T - t steps left
    pose_shift: np.ndarray  # (len(bank.episodes),) int64, per bank episode id
    solved: np.ndarray  # (len(bank.episodes),) bool

    @classmethod
    def build(cls, bank: SceneBank, episode_ids: np.ndarray, horizon: int) -> OracleValues:
        """Solve the targets of ``episode_ids`` for ``horizon`` steps (each target once)."""
        ids = np.unique(episode_ids)
        plan = bank.pose_plan[bank.episodes.pose[ids]].astype(np.int64)
        pairs, target = np.unique(
            np.stack([plan, bank.episodes.slot[ids].astype(np.int64)], axis=1),
            axis=0,
            return_inverse=True,
        )
        graph = target_graph(bank, pairs[:, 0], pairs[:, 1])
        pose_shift = np.zeros(len(bank.episodes), dtype=np.int64)
        pose_shift[ids] = graph.pose_shift[target.reshape(-1)]
        solved = np.zeros(len(bank.episodes), dtype=bool)
        solved[ids] = True
        return cls(
            next_state=graph.next_state,
            reward=graph.reward.astype(np.float64),
            value=optimal_values(graph.next_state, graph.reward, horizon),
            pose_shift=pose_shift,
            solved=solved,
        )

    @property
    def horizon(self) -> int:
        return self.value.shape[0] - 1

    def states(self, records: Rollout) -> np.ndarray:
        """(E, T + 1) states of the rollout's poses."""
        if records.action.shape[1] != self.horizon:
            raise ValueError(
                f"the Oracle was solved for {self.horizon} steps, the rollout has "
                f"{records.action.shape[1]}"
            )
        if not self.solved[records.episode].all():
            raise ValueError("the rollout holds episodes the Oracle was not solved for")
        return records.pose + self.pose_shift[records.episode][:, None]

    def action_values(self, episode: np.ndarray, pose: np.ndarray, step: np.ndarray) -> np.ndarray:
        """(M, A) float64 ``Q*_step`` at each ``pose`` for the target of bank ``episode``: the
        best return of each action there with ``T - step`` steps left (a teacher's labels)."""
        if not self.solved[episode].all():
            raise ValueError(
                "the Oracle was not solved for some of these episodes' targets: it covers the "
                "episodes it was built from"
            )
        reached = self.next_state[pose + self.pose_shift[episode]]  # (M, A)
        return self.reward[reached] + self.value[step[:, None] + 1, reached]

    def agreement(self, records: Rollout) -> float:
        """Share of the rollout's steps whose action is optimal at the state and step."""
        self.states(records)  # checks the horizon and the episodes
        n, horizon = records.action.shape
        q = self.action_values(
            np.repeat(records.episode, horizon),
            records.pose[:, :-1].reshape(-1),
            np.tile(np.arange(horizon), n),
        )
        chosen = q[np.arange(q.shape[0]), records.action.reshape(-1)]
        return float(np.mean(chosen >= q.max(axis=1) - TIE_TOLERANCE))

    def optimal_return(self, records: Rollout) -> np.ndarray:
        """(E,) the Oracle's return from each episode's start pose."""
        return self.value[0, self.states(records)[:, 0]]

    def regret(self, records: Rollout) -> float:
        """Mean of the optimal return minus the return collected (>= 0)."""
        return float(np.mean(self.optimal_return(records) - records.total_reward))


@dataclass(frozen=True)
class RTGCurve:
    """A return-conditioned policy's returns at each target return (its first RTG), every
    target rolled out on the same episodes, so that steps between targets compare paired."""

    targets: np.ndarray  # (G,) float64, increasing
    returns: np.ndarray  # (G, E) float64: row g, each episode's return at targets[g]
    expert_reward_mean: float  # the Expert's on the same episodes
    episode_ids: np.ndarray | None = None  # (E,) the bank episodes replayed, where known

    @property
    def reward_mean(self) -> np.ndarray:
        """(G,) mean return at each target."""
        return self.returns.mean(axis=1)

    @property
    def spearman(self) -> float:
        """Rank correlation of reward with target: 1 = a higher target always pays more, 0
        when the reward does not change with the target (the target does not steer at all)."""
        if self.targets.size < 2:
            return float("nan")
        if np.ptp(self.reward_mean) == 0:
            return 0.0
        return float(stats.spearmanr(self.targets, self.reward_mean).statistic)

    @property
    def slope(self) -> float:
        """Least-squares reward gained per unit of target return."""
        if self.targets.size < 2:
            return float("nan")
        if np.ptp(self.reward_mean) == 0:
            return 0.0  # exactly, where the fit leaves rounding noise
        return float(np.polyfit(self.targets, self.reward_mean, 1)[0])

    @property
    def spread(self) -> float:
        """Largest minus smallest mean return over the targets."""
        return float(np.ptp(self.reward_mean))

    @property
    def best_target(self) -> float:
        """The target with the highest mean return (the first of equals)."""
        return float(self.targets[int(np.argmax(self.reward_mean))])

    def difference(self, high: int, low: int) -> Interval:
        """Mean return at ``targets[high]`` minus at ``targets[low]``, with a 95 % bootstrap
        interval over the shared episodes (an episode's difficulty cancels out)."""
        return paired_difference(
            self.returns[high][None], self.returns[low][None], "mean", RTG_BOOTSTRAP_REPS, seed=0
        )

    @cached_property
    def steps(self) -> tuple[Interval, ...]:
        """Each target's mean return minus the previous target's, paired (G - 1 intervals)."""
        return tuple(self.difference(g + 1, g) for g in range(self.targets.size - 1))

    @cached_property
    def rise(self) -> Interval | None:
        """The last target's mean return minus the first's, paired (None for one target)."""
        return self.difference(self.targets.size - 1, 0) if self.targets.size > 1 else None

    @property
    def drops(self) -> int:
        """How many steps fall beyond noise: their interval lies below 0."""
        return sum(step.high < 0 for step in self.steps)

    def metrics(self, prefix: str = "rtg") -> dict[str, float]:
        """``<prefix>/val_reward_<target>`` per target and the summaries; with two targets or
        more, each step's paired difference ``<prefix>/step_<a>_<b>`` with its ``_low`` and
        ``_high`` bounds, the whole curve's ``<prefix>/rise`` (last target minus first, the
        same) and ``<prefix>/drops``: the steps whose interval lies below 0 (a target that
        pays less than the one below it beyond noise)."""
        curve = {
            f"{prefix}/val_reward_{target:g}": float(reward)
            for target, reward in zip(self.targets, self.reward_mean, strict=True)
        }
        summaries = {
            f"{prefix}/spearman": self.spearman,
            f"{prefix}/slope": self.slope,
            f"{prefix}/spread": self.spread,
        }
        if self.rise is None:
            return curve | summaries
        named = {
            f"step_{a:g}_{b:g}": step
            for a, b, step in zip(self.targets[:-1], self.targets[1:], self.steps, strict=True)
        }
        named["rise"] = self.rise
        intervals = {
            f"{prefix}/{name}{suffix}": value
            for name, interval in named.items()
            for suffix, value in (
                ("", interval.point),
                ("_low", interval.low),
                ("_high", interval.high),
            )
        }
        return curve | summaries | intervals | {f"{prefix}/drops": float(self.drops)}

    def to_json(self) -> dict:
        """Targets, mean returns, the summaries and every episode's returns (row per target)."""
        return {
            "targets": self.targets.tolist(),
            "reward_mean": self.reward_mean.tolist(),
            "expert_reward_mean": self.expert_reward_mean,
            "episodes": int(self.returns.shape[1]),
            "episode_ids": None if self.episode_ids is None else self.episode_ids.tolist(),
            "metrics": self.metrics(),
            "returns": self.returns.tolist(),
        }

    def format(self) -> str:
        """A plain-text table: per target its mean return and x Expert, and the paired step
        from the target before; then the rise from the first target to the last."""
        rows = [f"{'target':>7} {'reward':>13} {'x Expert':>8}   step from the target before"]
        steps = [None, *self.steps]
        for target, returns, step in zip(self.targets, self.returns, steps, strict=True):
            ratio = x_expert(returns, np.array([self.expert_reward_mean]))
            reward = f"{returns.mean():.2f} ± {returns.std():.2f}"
            change = "" if step is None else step.text(signed=True)
            rows.append(f"{target:>7g} {reward:>13} {ratio:>8.2f}   {change}")
        if self.rise is not None:
            rows.append(
                f"rise {self.targets[0]:g} -> {self.targets[-1]:g}: "
                f"{self.rise.text(signed=True)} (paired, 95 %), "
                f"Spearman {self.spearman:.2f}, {self.returns.shape[1]} episodes, "
                f"Expert {self.expert_reward_mean:.2f}"
            )
        return "\n".join(rows)


def pooled_rtg_steps(
    curves: Sequence[RTGCurve], reps: int = RTG_BOOTSTRAP_REPS
) -> tuple[list[Interval], Interval]:
    """Each step of several fits' curves (their training seeds) on the same episodes, and the
    rise from the first target to the last: the mean over fits and episodes of each episode's
    return at one target minus at the other, with a 95 % hierarchical bootstrap interval (fits
    drawn with replacement, then episodes within each), so seed-to-seed spread widens it."""
    first = curves[0]
    for curve in curves[1:]:
        same_episodes = (
            first.episode_ids is None
            or curve.episode_ids is None
            or np.array_equal(first.episode_ids, curve.episode_ids)
        )
        if not np.array_equal(curve.targets, first.targets) or not same_episodes:
            raise ConfigError(
                "pooled RTG curves need the same targets and episodes: give checkpoints "
                "trained on the same categories, or name them with --category"
            )
    # The fits' rows are the same fits at both targets: drawn together, as paired_difference,
    # which draws two policies' fits apart, would not.
    returns = np.stack([curve.returns for curve in curves])  # (fits, G, E)

    def difference(high: int, low: int) -> Interval:
        return interval_estimate(returns[:, high] - returns[:, low], "mean", reps, seed=0)

    groups = first.targets.size
    return [difference(g + 1, g) for g in range(groups - 1)], difference(groups - 1, 0)


def check_rtg_targets(targets: Sequence[float], name: str) -> None:
    """Refuse target returns that are not finite and strictly increasing, naming ``name``."""
    values = np.asarray(targets, dtype=np.float64)
    if not np.isfinite(values).all() or (np.diff(values) <= 0).any():
        raise ConfigError(f"{name} must be finite and increasing, got {list(targets)}")


def rtg_curve(
    policy_for: Callable[[float], Policy],
    env: BatchedEnv,
    episode_ids: np.ndarray,
    targets: Sequence[float],
    seed: int,
    batch_size: int,
) -> RTGCurve:
    """The :class:`RTGCurve` of the policies ``policy_for(target)`` on ``episode_ids``, the
    Expert's mean return beside it; each target replays the same episodes and seeds."""
    returns = [
        rollout_batches(policy_for(target), env, episode_ids, seed, batch_size).total_reward
        for target in targets
    ]
    return RTGCurve(
        targets=np.asarray(targets, dtype=np.float64),
        returns=np.stack(returns).astype(np.float64),
        episode_ids=np.asarray(episode_ids),
        expert_reward_mean=float(expert_returns(env.bank, episode_ids, env.horizon).mean()),
    )
