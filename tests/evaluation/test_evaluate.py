"""Evaluation: episode selection, the report's JSON form and the text table."""

import json
import logging

import numpy as np
import pytest

from activeview.envs import select_episodes
from activeview.evaluation import EvaluationReport, evaluate, format_table, sample_episodes

METRIC_KEYS = {
    "episodes",
    "reward_mean",
    "reward_std",
    "recall",
    "precision",
    "failure_rate",
    "histogram",
    "episode_rewards",
}


def test_report_schema_is_json_with_per_category_and_overall_metrics(scene_bank):
    pool = select_episodes(scene_bank, split="test")
    report = evaluate(scene_bank, "expert", "test", episodes=pool.size, seed=0)
    data = json.loads(json.dumps(report.to_json()))
    assert EvaluationReport.from_json(data) == report
    assert {"policy", "split", "horizon", "categories", "overall", "seed"} <= set(data)
    assert data["policy"] == "expert" and data["split"] == "test"
    names = np.array(scene_bank.plan_names)[scene_bank.episode_plan()[pool]]
    assert set(data["categories"]) == {name.split("/")[0] for name in names}
    for metrics in [*data["categories"].values(), data["overall"]]:
        assert set(metrics) == METRIC_KEYS
        assert metrics["histogram"]["edges"] == list(range(11))
        assert sum(metrics["histogram"]["counts"]) == metrics["episodes"]
    assert report.overall.episodes == pool.size == report.episodes_available
    assert sum(m.episodes for m in report.categories.values()) == pool.size


def test_evaluation_is_reproducible_and_the_oracle_bounds_every_policy(scene_bank):
    reports = {
        name: evaluate(scene_bank, name, "test", episodes=200, seed=4)
        for name in ("random", "expert", "oracle")
    }
    assert evaluate(scene_bank, "random", "test", episodes=200, seed=4) == reports["random"]
    best = reports["oracle"].overall.reward_mean
    assert best >= reports["expert"].overall.reward_mean
    assert best >= reports["random"].overall.reward_mean


def test_episodes_are_a_seeded_permutation_that_wraps_around(caplog):
    pool = np.arange(10, 20)
    first = sample_episodes(pool, 4, seed=1)
    np.testing.assert_array_equal(first, sample_episodes(pool, 4, seed=1))
    assert len(set(first)) == 4 and set(first) <= set(pool)
    with caplog.at_level(logging.WARNING):
        wrapped = sample_episodes(pool, 25, seed=1)
    assert "25 episodes requested but only 10 exist" in caplog.text
    assert sorted(wrapped[:10]) == list(pool)
    np.testing.assert_array_equal(wrapped[10:20], wrapped[:10])
    np.testing.assert_array_equal(wrapped[:4], first)


def test_more_episodes_than_the_split_holds_repeat_them(scene_bank, caplog):
    available = select_episodes(scene_bank, split="test").size
    with caplog.at_level(logging.WARNING):
        report = evaluate(scene_bank, "random", "test", episodes=available + 5, seed=0)
    assert report.overall.episodes == available + 5
    assert report.episodes_available == available and "episodes repeat" in caplog.text


def test_unknown_policy_and_split_are_clear_errors(scene_bank):
    with pytest.raises(ValueError, match="unknown policy 'greedy'"):
        evaluate(scene_bank, "greedy", "test", episodes=5, seed=0)
    with pytest.raises(ValueError, match="unknown split 'holdout': expected one of train, val"):
        evaluate(scene_bank, "random", "holdout", episodes=5, seed=0)


def test_table_has_a_row_per_category_and_overall(scene_bank):
    report = evaluate(scene_bank, "oracle", "test", episodes=30, seed=0)
    lines = format_table(report).splitlines()
    assert lines[0].startswith("policy oracle, split test")
    assert [line.split()[0] for line in lines[2:]] == [*report.categories, "overall"]
    overall = lines[-1].split()
    assert overall[1] == "30" and float(overall[2]) == round(report.overall.reward_mean, 2)


def test_the_report_lists_each_episode_s_return_per_category_and_overall(scene_bank):
    report = evaluate(scene_bank, "random", "test", 40, seed=3)
    overall = report.overall.episode_rewards
    assert len(overall) == 40
    assert np.mean(overall) == pytest.approx(report.overall.reward_mean, abs=1e-5)
    per_category = [m.episode_rewards for m in report.categories.values()]
    assert sorted(sum(per_category, ())) == pytest.approx(sorted(overall))
    for metrics in report.categories.values():
        assert len(metrics.episode_rewards) == metrics.episodes
        assert np.mean(metrics.episode_rewards) == pytest.approx(metrics.reward_mean, abs=1e-5)
