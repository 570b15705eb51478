"""Episode-reward and detection metrics of a rollout.

Definitions (the README repeats them). A *confident target-class detection* at a step is a
detection of the target's class with score >= 0.5 at the pose reached; it *hits* the target
when its IoU with the target's ground-truth box is >= 0.5. Both counts come from the bank
(``class_detections`` of the target's class and ``matched_detections`` of the target). One
object is matched by at most one detection, so a step has ``min(matched, 1)`` true positives
and the rest of its confident target-class detections are false positives.

- ``recall``: share of all steps at which the target is hit (``matched > 0``).
- ``precision``: true positives over confident target-class detections, summed over all
  steps (0 when there is no confident target-class detection at all).
- ``reward_mean`` / ``reward_std``: mean and population standard deviation of the episode
  return (the sum of the T per-step rewards).
- ``failure_rate``: share of episodes whose return is below ``FAILURE_RETURN`` (0.5).
- ``histogram``: counts of episode returns in the bins ``[0, 1), [1, 2), ..., [T - 1, T]``.
- ``episode_rewards``: every episode's return in rollout order (rounded to 1e-6), from which
  interquartile means and bootstrap intervals are computed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from activeview.evaluation.rollout import Rollout

FAILURE_RETURN = 0.5
# The scalar metrics, in the order tables and logs list them; each is a Metrics field.
METRICS = ("reward_mean", "reward_std", "recall", "precision", "failure_rate")


@dataclass(frozen=True)
class Histogram:
    edges: list[int]  # T + 1 integer bin edges 0..T
    counts: list[int]  # T episode counts


@dataclass(frozen=True)
class Metrics:
    episodes: int
    reward_mean: float
    reward_std: float
    recall: float
    precision: float
    failure_rate: float
    histogram: Histogram
    episode_rewards: tuple[float, ...] | None = None  # None in reports written before them

    def scalars(self) -> dict[str, float]:
        """The :data:`METRICS` by name."""
        return {name: float(getattr(self, name)) for name in METRICS}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Metrics:
        rewards = data.get("episode_rewards")
        histogram = data["histogram"]
        return cls(
            episodes=int(data["episodes"]),
            **{name: float(data[name]) for name in METRICS},
            histogram=Histogram(list(histogram["edges"]), list(histogram["counts"])),
            episode_rewards=None if rewards is None else tuple(float(r) for r in rewards),
        )


def compute_metrics(records: Rollout) -> Metrics:
    """The module's metrics over all episodes and steps of ``records``."""
    n_episodes, horizon = records.reward.shape
    if n_episodes == 0:
        raise ValueError("cannot compute metrics of a rollout without episodes")
    returns = records.total_reward
    true_positives = int(records.hit.sum())
    detections = int(records.class_detections.sum(dtype=np.int64))
    edges = np.arange(horizon + 1)
    counts, _ = np.histogram(returns, bins=edges)
    return Metrics(
        episodes=n_episodes,
        reward_mean=float(returns.mean()),
        reward_std=float(returns.std()),
        recall=true_positives / records.hit.size,
        precision=true_positives / detections if detections else 0.0,
        failure_rate=float((returns < FAILURE_RETURN).mean()),
        histogram=Histogram(edges=edges.tolist(), counts=counts.tolist()),
        episode_rewards=tuple(np.round(returns, 6).tolist()),
    )
