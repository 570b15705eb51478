"""Rollouts, metrics, the evaluation report and figures."""

from activeview.evaluation.evaluate import evaluate, format_table, sample_episodes, summarize
from activeview.evaluation.figures import plot_episode, plot_reward_map
from activeview.evaluation.metrics import FAILURE_RETURN, Histogram, Metrics, compute_metrics
from activeview.evaluation.rollout import Rollout, rollout

__all__ = [
    "FAILURE_RETURN",
    "Histogram",
    "Metrics",
    "Rollout",
    "compute_metrics",
    "evaluate",
    "format_table",
    "plot_episode",
    "plot_reward_map",
    "rollout",
    "sample_episodes",
    "summarize",
]
