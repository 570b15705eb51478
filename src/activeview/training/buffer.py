"""Trajectories of fixed horizon, the sampler that weighs them and the FIFO buffer that holds them.

Algorithm 1 of the paper keeps a buffer of N trajectories: filled by a behaviour policy offline,
then fed online with the learned policy's rollouts, each new trajectory evicting the oldest.
Training draws trajectories with probability proportional to the variance of their rewards.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from activeview.data.bank import SceneBank
from activeview.evaluation.rollout import Rollout
from activeview.world.catalog import N_ACTIONS

SAMPLERS = ("variance", "length", "uniform", "return", "top")

_DTYPES = {
    "episode": np.int64,
    "slot": np.int64,
    "pose": np.int64,
    "action": np.int64,
    "reward": np.float32,
}


def returns_to_go(reward: np.ndarray) -> np.ndarray:
    """(N, T) float32 ``RTG_t = sum_{t' >= t} reward[t']``, the hindsight (true) returns."""
    tail_sums = np.cumsum(reward[:, ::-1], axis=1, dtype=np.float64)[:, ::-1]
    return np.ascontiguousarray(tail_sums, dtype=np.float32)


@dataclass(frozen=True)
class Trajectories:
    """N trajectories of T steps: step ``t`` acts ``action[:, t]`` from ``pose[:, t]`` and earns
    ``reward[:, t]``, the target's score at ``pose[:, t + 1]`` (the layout of a Rollout)."""

    episode: np.ndarray  # (N,) int64, index into bank.episodes
    slot: np.ndarray  # (N,) int64, target object slot
    pose: np.ndarray  # (N, T + 1) int64, the start pose first
    action: np.ndarray  # (N, T) int64
    reward: np.ndarray  # (N, T) float32

    def __post_init__(self) -> None:
        for name, dtype in _DTYPES.items():
            value = getattr(self, name)
            if not isinstance(value, np.ndarray) or value.dtype != dtype:
                kind = getattr(value, "dtype", type(value).__name__)
                raise ValueError(
                    f"Trajectories.{name} must be a {dtype.__name__} array, got {kind}"
                )
        n = len(self.episode)
        if self.episode.ndim != 1 or self.slot.shape != (n,):
            raise ValueError(
                f"Trajectories.episode and .slot must both have shape (N,), got "
                f"{self.episode.shape} and {self.slot.shape}"
            )
        if self.action.ndim != 2 or self.action.shape[0] != n or self.action.shape[1] < 1:
            raise ValueError(
                f"Trajectories.action must have shape (N={n}, T>=1), got {self.action.shape}"
            )
        horizon = self.action.shape[1]
        if self.reward.shape != (n, horizon) or self.pose.shape != (n, horizon + 1):
            raise ValueError(
                f"Trajectories.reward and .pose must have shapes ({n}, {horizon}) and "
                f"({n}, {horizon + 1}), got {self.reward.shape} and {self.pose.shape}"
            )
        for name in ("episode", "slot", "pose"):
            if n and getattr(self, name).min() < 0:
                raise ValueError(f"Trajectories.{name} must be non-negative indices")
        if n and (self.action.min() < 0 or self.action.max() >= N_ACTIONS):
            raise ValueError(f"Trajectories.action must lie in [0, {N_ACTIONS})")
        if not np.isfinite(self.reward).all():
            raise ValueError("Trajectories.reward must be finite")

    @property
    def horizon(self) -> int:
        return int(self.action.shape[1])

    def __len__(self) -> int:
        return int(self.episode.shape[0])

    @property
    def rtg(self) -> np.ndarray:
        """(N, T) float32 hindsight returns-to-go (relabelled from the rewards obtained)."""
        return returns_to_go(self.reward)

    @property
    def returns(self) -> np.ndarray:
        """(N,) float64 episode returns."""
        return self.reward.sum(axis=1, dtype=np.float64)

    @classmethod
    def from_rollout(cls, rollout: Rollout, bank: SceneBank) -> Trajectories:
        """The rollout's episodes, with the target slot looked up in the bank's episodes."""
        episode = np.asarray(rollout.episode, dtype=np.int64)
        return cls(
            episode=episode,
            slot=bank.episodes.slot[episode].astype(np.int64),
            pose=np.asarray(rollout.pose, dtype=np.int64),
            action=np.asarray(rollout.action, dtype=np.int64),
            reward=np.asarray(rollout.reward, dtype=np.float32),
        )

    @classmethod
    def concat(cls, first: Trajectories, second: Trajectories) -> Trajectories:
        """``first`` followed by ``second`` (same horizon)."""
        if first.horizon != second.horizon:
            raise ValueError(
                f"cannot concatenate trajectories of horizons {first.horizon} and {second.horizon}"
            )
        return cls(
            **{
                f.name: np.concatenate([getattr(first, f.name), getattr(second, f.name)])
                for f in fields(cls)
            }
        )

    def take(self, index: np.ndarray | slice) -> Trajectories:
        """The trajectories selected by ``index`` (a slice, boolean mask or integer indices)."""
        return Trajectories(**{f.name: getattr(self, f.name)[index] for f in fields(self)})

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The fields as a dict of numpy arrays (views, not copies), for npz files and state."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> Trajectories:
        """Inverse of :meth:`to_arrays`; missing fields or wrong dtypes are a ValueError."""
        missing = [name for name in _DTYPES if name not in arrays]
        if missing:
            raise ValueError(f"trajectory arrays lack the fields {missing}")
        return cls(**{name: np.asarray(arrays[name]) for name in _DTYPES})


def trajectory_weights(
    reward: np.ndarray,
    scheme: str,
    floor: float,
    temperature: float = 1.0,
    top_fraction: float = 0.1,
    groups: np.ndarray | None = None,
) -> np.ndarray:
    """(N,) probabilities of drawing each trajectory of ``reward`` (N, T); they sum to 1.

    ``"variance"`` (the paper): ``p_i ∝ Var(reward_i) + floor * mean_j Var(reward_j)``; the floor
    keeps flat trajectories (e.g. a target never seen) reachable, and all-flat rewards give
    uniform weights. ``"length"`` (the original DT): ``p_i ∝ T_i``, which for the fixed-length
    trajectories here equals ``"uniform"``. ``"return"`` (not in the paper): ``p_i ∝
    exp(R_i / temperature)`` of the episode returns R, which favours the best trajectories.
    ``"top"`` (filtered behaviour cloning, %BC: Chen et al. 2021, Emmons et al. 2022): uniform
    over the ``ceil(top_fraction * N)`` highest returns, every trajectory tied with the last
    of them included, and 0 for the rest; with ``groups`` (N,) (e.g. each trajectory's floor
    plan) the best share of each group instead, so that every group keeps trajectories.
    """
    if scheme not in SAMPLERS:
        raise ValueError(f"unknown data.sampler {scheme!r}: expected one of {', '.join(SAMPLERS)}")
    if not floor >= 0:
        raise ValueError(f"data.variance_floor must be non-negative, got {floor}")
    if not temperature > 0:
        raise ValueError(f"data.return_temperature must be positive, got {temperature}")
    if not 0 < top_fraction <= 1:
        raise ValueError(f"data.top_fraction must lie in (0, 1], got {top_fraction}")
    if reward.ndim != 2 or reward.shape[0] == 0:
        raise ValueError(f"expected rewards of shape (N>=1, T), got {reward.shape}")
    if scheme == "variance":
        variance = reward.var(axis=1, dtype=np.float64)
        weight = variance + floor * variance.mean()
    elif scheme == "return":
        returns = reward.sum(axis=1, dtype=np.float64)
        weight = np.exp((returns - returns.max()) / temperature)  # shifted: no overflow
    elif scheme == "top":
        returns = reward.sum(axis=1, dtype=np.float64)
        weight = top_share(returns, top_fraction, groups).astype(np.float64)
    else:  # every trajectory has T steps
        weight = np.full(reward.shape[0], float(reward.shape[1]))
    total = weight.sum()
    if total <= 0:
        return np.full(reward.shape[0], 1.0 / reward.shape[0])
    return weight / total


def top_share(returns: np.ndarray, fraction: float, groups: np.ndarray | None) -> np.ndarray:
    """(N,) bool: within each group (all one group when ``groups`` is None), the
    ``ceil(fraction * size)`` highest ``returns`` and every return tied with the last of them."""
    groups = np.zeros(len(returns), dtype=np.int64) if groups is None else np.asarray(groups)
    if groups.shape != returns.shape:
        raise ValueError(f"expected one group per trajectory ({returns.shape}), got {groups.shape}")
    order = np.lexsort((-returns, groups))  # by group, then best return first
    sorted_groups = groups[order]
    first = np.flatnonzero(np.r_[True, sorted_groups[1:] != sorted_groups[:-1]])
    sizes = np.diff(np.r_[first, len(order)])
    kept = np.ceil(np.round(fraction * sizes, 6)).astype(np.int64)  # 0.07 * 100 is 7.000...1
    threshold = returns[order[first + kept - 1]]
    return returns >= threshold[np.searchsorted(sorted_groups[first], groups)]


def effective_sample_size(weights: np.ndarray) -> float:
    """Kish's effective sample size ``1 / sum(p_i^2)`` of sampling weights (N,), normalised
    here: N when the draws are uniform, 1 when one trajectory takes them all."""
    p = np.asarray(weights, dtype=np.float64)
    if p.ndim != 1 or p.size == 0 or not (np.isfinite(p).all() and (p >= 0).all()):
        raise ValueError(f"expected (N>=1,) finite non-negative weights, got {p!r}")
    if not p.sum() > 0:
        raise ValueError("expected weights with a positive sum, got all zeros")
    p = p / p.sum()
    return float(1.0 / np.square(p).sum())


class TrajectoryBuffer:
    """A trajectory-level FIFO of ``capacity`` trajectories (the paper's buffer of size N).

    ``extend`` appends and drops the oldest trajectories beyond capacity ("remove the first
    point", Algorithm 1). Every change replaces :attr:`trajectories` with a new object, so a
    reader can tell a changed buffer by identity. The first ``extend`` is the offline fill;
    :meth:`collected_online` tells the later trajectories (the online rollouts) apart.
    """

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"data.buffer_size must be at least 1, got {capacity}")
        self.capacity = capacity
        self.added = 0  # trajectories ever added, evicted ones included
        self.offline_count: int | None = None  # trajectories of the first extend
        self._contents: Trajectories | None = None

    def __len__(self) -> int:
        return 0 if self._contents is None else len(self._contents)

    @property
    def trajectories(self) -> Trajectories:
        """The current contents, oldest first."""
        if self._contents is None:
            raise RuntimeError("the trajectory buffer is empty: extend it first")
        return self._contents

    def extend(self, trajectories: Trajectories) -> None:
        """Append ``trajectories``, evicting the oldest beyond capacity."""
        if len(trajectories) == 0:
            return
        merged = (
            trajectories
            if self._contents is None
            else Trajectories.concat(self._contents, trajectories)
        )
        self._contents = merged.take(slice(max(len(merged) - self.capacity, 0), None))
        if self.offline_count is None:
            self.offline_count = len(trajectories)
        self.added += len(trajectories)

    def collected_online(self) -> np.ndarray:
        """(len,) bool, oldest first: True for trajectories added after the offline fill."""
        first = self.added - len(self)
        return np.arange(first, self.added) >= (self.offline_count or 0)

    def state_dict(self) -> dict:
        """Counters and, when not empty, the contents as numpy arrays."""
        state: dict = {"capacity": self.capacity, "added": self.added}
        if self._contents is not None:
            state["offline_count"] = self.offline_count
            state["trajectories"] = {k: v.copy() for k, v in self._contents.to_arrays().items()}
        return state

    def load_state_dict(self, state: Mapping) -> None:
        """Restore :meth:`state_dict`'s buffer exactly; its capacity must match this one's."""
        if int(state["capacity"]) != self.capacity:
            raise ValueError(
                f"the saved buffer holds up to {state['capacity']} trajectories but "
                f"data.buffer_size is {self.capacity}: resume with the same data.buffer_size"
            )
        saved = state.get("trajectories")
        self._contents = None if saved is None else Trajectories.from_arrays(saved)
        self.added = int(state["added"])
        # Checkpoints from before the key was saved were always filled with one capacity.
        filled = int(state.get("offline_count", self.capacity))
        self.offline_count = None if saved is None else filled
