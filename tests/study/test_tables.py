"""Table I, Table II, Figure 3, IQM and the paper comparison from synthetic reports."""

from __future__ import annotations

import csv
import io
from dataclasses import replace

import numpy as np
import pytest

from activeview.evaluation.report import EvaluationReport
from activeview.evaluation.statistics import iqm
from activeview.study.paper import TABLE_I, paper_ratio_to_expert
from activeview.study.results import BootstrapConfig, Reproduction, RunResult
from activeview.study.tables import (
    figure_three,
    iqm_table,
    ordering_table,
    paper_comparison,
    table_one,
    table_two,
    write_tables,
)

FULL = "rgb+depth+target+class"
BOOTSTRAP = BootstrapConfig(reps=200, seed=0)


def report(category: str, rewards, recall: float = 0.5, precision: float = 0.8, per_episode=True):
    rewards = np.asarray(rewards, dtype=np.float64)
    metrics = {
        "episodes": rewards.size,
        "reward_mean": float(rewards.mean()),
        "reward_std": float(rewards.std()),
        "recall": recall,
        "precision": precision,
        "failure_rate": float((rewards < 0.5).mean()),
        "histogram": {
            "edges": list(range(11)),
            "counts": np.histogram(rewards, bins=np.arange(11))[0].tolist(),
        },
    }
    if per_episode:
        metrics["episode_rewards"] = rewards.tolist()
    return EvaluationReport.from_json(
        {"policy": "p", "split": "test", "horizon": 10, "categories": {category: metrics}}
        | {"overall": metrics}
    )


def result(method, category, seed, rewards, observation=FULL, **kwargs) -> RunResult:
    return RunResult(method, category, seed, observation, report(category, rewards, **kwargs))


def missing(method, category, seed, observation=FULL, reason="exit code 1: boom") -> RunResult:
    return RunResult(method, category, seed, observation, None, reason)


def reproduction(results, methods, categories=("kitchen",), seeds=(0, 1), **kwargs):
    observations = dict.fromkeys(methods, FULL)
    return Reproduction(
        tuple(results), tuple(methods), tuple(categories), tuple(seeds), observations, **kwargs
    )


def cell(table, method: str, column: str) -> str:
    row = next(r for r in table.rows if r[0] == method)
    return row[table.header.index(column)]


def test_table_one_is_the_mean_and_sample_std_over_seeds():
    runs = [
        result("dt-online-expert", "kitchen", 0, [1.0, 3.0], recall=0.2, precision=0.6),
        result("dt-online-expert", "kitchen", 1, [3.0, 5.0], recall=0.4, precision=0.8),
    ]
    table = table_one(reproduction(runs, ["dt-online-expert"]))
    # per-seed means 2 and 4: mean 3, sample std sqrt(2)
    assert cell(table, "DT-Online-Expert", "kitchen reward") == "3.00 ± 1.41"
    assert cell(table, "DT-Online-Expert", "kitchen recall") == "0.300"
    assert cell(table, "DT-Online-Expert", "kitchen precision") == "0.700"
    (record,) = table.records
    assert record["reward_mean"] == pytest.approx(3.0)
    assert record["reward_std"] == pytest.approx(np.sqrt(2.0))
    assert record["seeds"] == 2 and record["missing_seeds"] == ""


def test_one_seed_says_n_1_and_has_no_std():
    runs = [result("expert", "kitchen", 0, [2.0, 4.0])]
    table = table_one(reproduction(runs, ["expert"], seeds=(0,)))
    assert cell(table, "Expert", "kitchen reward") == "3.00 (n=1)"
    assert np.isnan(table.records[0]["reward_std"])
    assert any("n=1" in note for note in table.notes)


def test_a_missing_run_is_shown_as_missing_never_averaged_away():
    runs = [
        result("dqn", "kitchen", 0, [2.0, 2.0]),
        missing("dqn", "kitchen", 1),
        missing("dqn", "bathroom", 0),
        missing("dqn", "bathroom", 1),
    ]
    table = table_one(reproduction(runs, ["dqn"], categories=("bathroom", "kitchen")))
    assert cell(table, "DQN", "kitchen reward") == "2.00 (1/2 seeds)"
    assert cell(table, "DQN", "bathroom reward") == "missing"
    assert cell(table, "DQN", "bathroom recall") == "missing"
    note = next(n for n in table.notes if n.startswith("missing runs"))
    assert "(3 of 4)" in note and "DQN kitchen seed 1" in note and "exit code 1: boom" in note
    kitchen = next(r for r in table.records if r["category"] == "kitchen")
    assert (
        kitchen["seeds"] == 1 and kitchen["seeds_planned"] == 2 and kitchen["missing_seeds"] == "1"
    )


def test_the_oracle_row_follows_the_methods():
    runs = [result(m, "kitchen", 0, [1.0]) for m in ("random", "expert", "oracle")]
    table = table_one(reproduction(runs, ["random", "expert", "oracle"], seeds=(0,)))
    assert [row[0] for row in table.rows] == ["Random", "Expert", "Oracle"]


def test_table_two_has_the_papers_column_order():
    variants = {
        "rgb+depth": FULL,
        "without-both": "target+class",
        "without-rgb": "depth+target+class",
    }
    runs = [
        result("dt-online-expert", "kitchen", 0, [6.0], observation=FULL),
        result("dt-online-expert", "kitchen", 0, [4.0], observation="target+class"),
        missing("dt-online-expert", "kitchen", 0, observation="depth+target+class"),
    ]
    data = reproduction(
        runs,
        ["dt-online-expert"],
        seeds=(0,),
        ablation_method="dt-online-expert",
        ablation=variants,
    )
    table = table_two(data)
    assert table.header == ("category", "w/o Both", "w/o RGB", "Depth+RGB")
    assert table.rows == (("kitchen", "4.00 (n=1)", "missing", "6.00 (n=1)"),)
    assert table_two(reproduction(runs, ["dt-online-expert"])) is None


def test_figure_three_pools_histograms_over_categories_and_seeds():
    runs = [
        result("random", "kitchen", 0, [0.2, 0.4, 1.5, 9.5]),
        result("random", "bathroom", 0, [0.3, 2.5, 2.6, 10.0]),
        result("expert", "kitchen", 0, [5.0]),
        missing("expert", "bathroom", 0),
    ]
    data = reproduction(runs, ["random", "expert"], categories=("bathroom", "kitchen"), seeds=(0,))
    table, pooled = figure_three(data)
    assert table.header == ("episode reward", "Random", "Expert")
    assert table.rows[0] == ("[0, 1)", "37.5%", "0.0%")
    assert table.rows[2] == ("[2, 3)", "25.0%", "0.0%")
    assert table.rows[-1] == ("[9, 10]", "25.0%", "0.0%")
    assert sum(pooled["Random"].counts) == 8
    assert any("Expert bathroom seed 0" in note for note in table.notes)


def test_iqm_pools_seeds_and_episodes_with_a_bootstrap_interval():
    seed0, seed1 = [0.0, 1.0, 2.0, 3.0], [4.0, 5.0, 6.0, 100.0]
    runs = [result("sac", "kitchen", 0, seed0), result("sac", "kitchen", 1, seed1)]
    table = iqm_table(reproduction(runs, ["sac"]), BOOTSTRAP)
    record = next(r for r in table.records if r["category"] == "kitchen")
    assert record["point"] == pytest.approx(iqm(np.array([seed0, seed1])))
    assert record["point"] == pytest.approx(3.5)  # the middle four of eight
    assert record["low"] <= record["point"] <= record["high"]
    assert cell(table, "SAC", "kitchen").startswith("3.50 [")
    pooled = next(r for r in table.records if r["category"] == "all")
    assert pooled["point"] == pytest.approx(record["point"])  # one category: the same scores


def test_iqm_drops_a_missing_seed_and_reads_n_a_without_per_episode_rewards():
    runs = [result("sac", "kitchen", 0, [1.0, 2.0, 3.0, 4.0]), missing("sac", "kitchen", 1)]
    runs += [result("dqn", "kitchen", s, [1.0], per_episode=False) for s in (0, 1)]
    table = iqm_table(reproduction(runs, ["sac", "dqn"]), BOOTSTRAP)
    sac = next(r for r in table.records if r["method"] == "sac" and r["category"] == "kitchen")
    assert sac["seeds"] == 1 and sac["point"] == pytest.approx(2.5)
    assert cell(table, "DQN", "kitchen") == "n/a"
    assert any("no per-episode rewards in the reports of DQN" in n for n in table.notes)
    assert any("SAC kitchen seed 1" in n for n in table.notes)


def test_the_paper_comparison_is_in_ratios_to_the_expert():
    runs = [result("expert", "bathroom", s, [2.0, 2.0]) for s in (0, 1)]
    runs += [result("dt-online-expert", "bathroom", s, [4.0, 4.0]) for s in (0, 1)]
    runs += [missing("random", "bathroom", s) for s in (0, 1)]
    data = reproduction(runs, ["random", "expert", "dt-online-expert"], categories=("bathroom",))
    table = paper_comparison(data, BOOTSTRAP)
    paper = paper_ratio_to_expert("dt-online-expert", "bathroom")
    assert paper == pytest.approx(TABLE_I["dt-online-expert"]["bathroom"].reward / 6.10)
    assert cell(table, "DT-Online-Expert", "bathroom") == f"2.00 [2.00, 2.00] / {paper:.2f}"
    assert cell(table, "Expert", "bathroom") == "1.00 / 1.00"  # by definition, no interval
    assert cell(table, "Random", "bathroom").startswith("missing / ")
    assert cell(table, "DT-Online-Expert", "rank") == "1 / 1"
    assert cell(table, "Random", "rank") == "- / 3"
    record = next(r for r in table.records if r["method"] == "dt-online-expert")
    assert record["ratio"] == pytest.approx(2.0) and record["paper_ratio"] == pytest.approx(paper)


def test_the_paper_comparison_gives_failure_rates_beside_the_expert_s():
    # Expert: half its episodes fail in each category; the DT: a quarter in one, none in the other.
    runs = [result("expert", c, s, [0.0, 2.0]) for c in ("bathroom", "kitchen") for s in (0, 1)]
    runs += [result("dt-online-expert", "bathroom", s, [0.2, 3.0, 3.0, 3.0]) for s in (0, 1)]
    runs += [result("dt-online-expert", "kitchen", s, [3.0, 3.0]) for s in (0, 1)]
    runs += [result("random", "bathroom", s, [0.0, 1.0]) for s in (0, 1)]
    runs += [missing("random", "kitchen", s) for s in (0, 1)]
    methods = ["random", "expert", "dt-online-expert"]
    table = paper_comparison(
        reproduction(runs, methods, categories=("bathroom", "kitchen")), BOOTSTRAP
    )
    assert cell(table, "Expert", "failure rate") == "0.500"
    assert cell(table, "Expert", "x Expert's failures") == "1.00x"
    assert cell(table, "DT-Online-Expert", "failure rate") == "0.125"
    assert cell(table, "DT-Online-Expert", "x Expert's failures") == "0.25x"
    assert cell(table, "Random", "failure rate") == "missing"  # no kitchen run
    assert cell(table, "Random", "x Expert's failures") == "missing"
    (record,) = [
        r for r in table.records if (r["method"], r["category"]) == ("dt-online-expert", "bathroom")
    ]
    assert record["failure_rate"] == pytest.approx(0.25)


def test_write_tables_writes_markdown_csv_and_png_of_every_table(tmp_path):
    methods = ["random", "expert", "dt-online-random", "dt-online-expert", "oracle"]
    rng = np.random.default_rng(0)
    runs = [
        result(m, c, s, rng.uniform(0, 10, size=20))
        for m in methods
        for c in ("bathroom", "kitchen")
        for s in (0, 1)
    ]
    runs += [
        result("dt-online-expert", c, s, [1.0] * 20, observation="target+class")
        for c in ("bathroom", "kitchen")
        for s in (0, 1)
    ]
    data = reproduction(
        runs,
        methods,
        categories=("bathroom", "kitchen"),
        ablation_method="dt-online-expert",
        ablation={"rgb+depth": FULL, "without-both": "target+class"},
    )
    written = write_tables(data, tmp_path / "out", BOOTSTRAP)
    names = {p.name for p in written}
    for stem in ("table1", "table2", "figure3", "iqm", "paper_comparison", "ordering"):
        assert {f"{stem}.md", f"{stem}.csv", f"{stem}.png"} <= names
    assert (tmp_path / "out" / "table1.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = list(csv.DictReader(io.StringIO((tmp_path / "out" / "table1.csv").read_text())))
    assert len(rows) == len(methods) * 2
    summary = (tmp_path / "out" / "tables.md").read_text()
    assert "### Table I" in summary and "### Table II" in summary and "missing runs" not in summary


def test_the_ordering_table_pairs_each_step_on_the_same_episodes():
    rng = np.random.default_rng(0)
    difficulty = rng.uniform(0, 8, size=40)  # the same 40 episodes for every method
    offsets = {"expert": 0.0, "dt-online-random": 0.0, "dt-offline": 0.2, "dt-online-expert": 0.4}
    runs = [
        result(m, "kitchen", s, difficulty + offset + rng.normal(0, 0.05, size=40))
        for m, offset in offsets.items()
        for s in (0, 1, 2)
    ]
    data = reproduction(runs, list(offsets), seeds=(0, 1, 2))
    table = ordering_table(data, BOOTSTRAP)
    assert [row[0] for row in table.rows] == [
        "DT-Online-Expert - DT-Offline",
        "DT-Offline - DT-Online-Random",
        "DT-Online-Expert - DT-Online-Random",
        "DT-Online-Expert - Expert",
    ]
    first = next(r for r in table.records if r["minus"] == "dt-offline" and r["category"] == "all")
    assert first["point"] == pytest.approx(0.2, abs=0.03)
    assert 0.0 < first["low"] < 0.2 < first["high"] < 0.4  # apart, though sd 2.3 per episode
    last = next(r for r in table.records if r["minus"] == "expert" and r["category"] == "kitchen")
    assert last["low"] > 0.3
    # a method evaluated on other episodes is not paired with the rest
    shuffled = [
        result("dt-offline", "kitchen", s, rng.permutation(difficulty) + 0.2) for s in (0, 1, 2)
    ]
    other = [r for r in runs if r.method != "dt-offline"]
    other += [replace(r, report=replace(r.report, seed=7)) for r in shuffled]
    table = ordering_table(reproduction(other, list(offsets), seeds=(0, 1, 2)), BOOTSTRAP)
    assert cell(table, "DT-Online-Expert - DT-Offline", "kitchen") == "n/a"
    assert cell(table, "DT-Online-Expert - Expert", "kitchen").startswith("+0.4")
    assert ordering_table(reproduction(runs[:3], ["expert"]), BOOTSTRAP) is None
