"""Rollouts, metrics, the evaluation report, interval statistics and figures.

Nothing here knows of training or MLflow: a policy is anything with the batched
:class:`~activeview.policies.base.Policy` interface.
"""

from activeview.evaluation.evaluate import evaluate, evaluate_policy, format_table, sample_episodes
from activeview.evaluation.figures import (
    plot_episode,
    plot_grouped_bars,
    plot_intervals,
    plot_reward_histograms,
    plot_reward_map,
    plot_rtg_curve,
)
from activeview.evaluation.metrics import (
    FAILURE_RETURN,
    METRICS,
    Histogram,
    Metrics,
    compute_metrics,
)
from activeview.evaluation.report import EvaluationReport, summarize
from activeview.evaluation.rollout import Rollout, rollout
from activeview.evaluation.statistics import (
    Interval,
    interval_estimate,
    iqm,
    paired_difference,
    ratio_to_reference,
)

__all__ = [
    "FAILURE_RETURN",
    "METRICS",
    "EvaluationReport",
    "Histogram",
    "Interval",
    "Metrics",
    "Rollout",
    "compute_metrics",
    "evaluate",
    "evaluate_policy",
    "format_table",
    "interval_estimate",
    "iqm",
    "paired_difference",
    "plot_episode",
    "plot_grouped_bars",
    "plot_intervals",
    "plot_reward_histograms",
    "plot_reward_map",
    "plot_rtg_curve",
    "ratio_to_reference",
    "rollout",
    "sample_episodes",
    "summarize",
]
