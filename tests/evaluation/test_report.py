"""The typed evaluation report: one list of metric names, one way to flatten them, JSON."""

import json

import pytest

from activeview.evaluation import METRICS, EvaluationReport, evaluate


@pytest.fixture(scope="module")
def report(scene_bank) -> EvaluationReport:
    return evaluate(scene_bank, "random", "test", episodes=30, seed=0)


def test_metrics_are_every_scalar_overall_and_per_category(report) -> None:
    flat = report.metrics("val")
    expected = {f"val/{name}" for name in METRICS}
    expected |= {f"val/{category}/{name}" for category in report.categories for name in METRICS}
    assert set(flat) == expected
    assert flat["val/reward_mean"] == report.overall.reward_mean
    category, metrics = next(iter(report.categories.items()))
    assert flat[f"val/{category}/failure_rate"] == metrics.failure_rate
    assert set(report.metrics("online", per_category=False)) == {f"online/{n}" for n in METRICS}


def test_json_round_trips_and_leaves_unset_fields_out(report) -> None:
    data = json.loads(json.dumps(report.to_json()))
    assert EvaluationReport.from_json(data) == report
    assert "checkpoint" not in data
    named = report.renamed("dt@offline", checkpoint="offline.ckpt")
    assert named.to_json()["policy"] == "dt@offline"
    assert named.to_json()["checkpoint"] == "offline.ckpt"


def test_a_report_written_before_per_episode_rewards_still_reads(report) -> None:
    data = report.to_json()
    for metrics in [data["overall"], *data["categories"].values()]:
        del metrics["episode_rewards"]
    old = EvaluationReport.from_json(data)
    assert old.overall.episode_rewards is None
    assert old.overall.reward_mean == report.overall.reward_mean
