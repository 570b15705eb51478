"""Lever ablations: the file is checked whole, fits are planned per lever and seed, the table is
each row's multiple of the Expert on the same episodes."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from activeview.cli.fit import build_cli
from activeview.cli.main import main
from activeview.evaluation.evaluate import evaluate
from activeview.study.ablation import (
    ablation_table,
    comparison_table,
    curve_matrix,
    dataset_world_hash,
    diagnostics_table,
    finished_fits,
    load_ablation,
    open_ablation_store,
    ordering_table,
    plan_fits,
    rtg_table,
)
from activeview.utils.errors import ConfigError
from activeview.world.config import SplitSizes, load_world_config

CONFIG = "configs/experiment/quickstart_cached.yaml"


def write(tmp_path, text: str):
    path = tmp_path / "ablation.yaml"
    path.write_text(text)
    return path


def spec(tmp_path, levers: str = f"  base: {{config: {CONFIG}}}\n", extra: str = ""):
    text = f"dataset: data/quickstart\nexperiment: lever-test\nseeds: [0, 1, 2]\n{extra}levers:\n"
    return load_ablation(write(tmp_path, text + levers))


def test_the_shipped_ablation_plans_one_fit_per_lever_and_seed():
    ablation = load_ablation("configs/ablation/quickstart.yaml")
    fits = plan_fits(ablation)
    assert len(fits) == len(ablation.levers) * len(ablation.seeds)
    assert len({fit.label for fit in fits}) == len(fits)
    teacher = next(fit for fit in fits if fit.method == "oracle-teacher" and fit.seed == 2)
    assert teacher.args[teacher.args.index("--seed_everything") + 1] == "2"
    mixture = next(fit for fit in fits if fit.method == "behaviour-mixture")
    assert '{"oracle": 0.5, "expert": 0.5}' in mixture.args


@pytest.mark.parametrize("path", sorted(Path("configs/ablation").glob("*.yaml")), ids=str)
def test_every_shipped_row_parses_as_a_fit_with_its_overrides(path, tiny_dataset):
    # A mistyped override key would otherwise surface only when its fit starts, hours in.
    for fit in plan_fits(load_ablation(path, dataset=tiny_dataset)):
        if fit.seed == 0:
            args = ["--config", str(fit.config), *fit.args, "--trainer.fast_dev_run", "true"]
            cli = build_cli(args)
            assert cli.datamodule.dataset == str(tiny_dataset) and cli.model.hparams.seed == 0


@pytest.mark.parametrize(
    ("levers", "message"),
    [
        ("  base: {config: configs/experiment/absent.yaml}\n", "levers.base.config .* not exist"),
        (
            f"  base: {{config: {CONFIG}, overrides: {{seed_everything: 3}}}}\n",
            r"levers.base.overrides sets \['seed_everything'\]",
        ),
        (f"  base: {{config: {CONFIG}, colour: red}}\n", "colour"),
        (
            f"  base: {{config: {CONFIG}, baseline: bsae}}\n",
            r"levers.base.baseline 'bsae' is not another row of this file: name one of \[\]",
        ),
    ],
)
def test_a_bad_lever_is_refused_naming_it(tmp_path, levers, message):
    with pytest.raises(ConfigError, match=message):
        spec(tmp_path, levers)


def test_rows_are_multiples_of_the_expert_on_the_same_episodes(tmp_path, scene_bank):
    ablation = spec(
        tmp_path,
        f"  expert: {{config: {CONFIG}}}\n  random: {{config: {CONFIG}}}\n"
        f"  missing: {{config: {CONFIG}}}\n",
    )
    expert = evaluate(scene_bank, "expert", "test", 200, 0)
    randoms = [evaluate(scene_bank, "random", "test", 200, 0)] * 3  # fits share the episodes
    table = ablation_table(
        ablation, {"expert": [expert] * 3, "random": randoms, "missing": []}, expert
    )
    expert_row, random_row, missing_row = table.rows
    assert expert_row[3].startswith("1.00 [") and expert_row[-1] == "1.00"
    ratio = sum(r.overall.reward_mean for r in randoms) / 3 / expert.overall.reward_mean
    assert random_row[3].startswith(f"{ratio:.2f} [")
    low, high = (float(x) for x in random_row[3].split("[")[1].rstrip("]").split(", "))
    assert low <= ratio <= high
    assert missing_row[1] == "0/3" and [r["lever"] for r in table.records] == ["expert", "random"]
    assert len(table.header) == len(expert_row)


def test_the_paired_ratio_draws_the_episodes_together_with_the_experts(tmp_path, scene_bank):
    ablation = spec(tmp_path, f"  expert: {{config: {CONFIG}}}\n  random: {{config: {CONFIG}}}\n")
    expert = evaluate(scene_bank, "expert", "test", 200, 0)
    random = evaluate(scene_bank, "random", "test", 200, 0)
    table = ablation_table(ablation, {"expert": [expert] * 3, "random": [random] * 3}, expert)
    column = table.header.index("x Expert [95 % CI, paired]")
    assert column == table.header.index("x Expert [95 % CI]") + 1
    expert_row, random_row = table.rows
    # the Expert against itself: its episodes cancel when paired, not when drawn independently
    assert expert_row[column] == "1.00 [1.00, 1.00]" != expert_row[column - 1]
    record = table.records[1]
    assert random_row[column].startswith(random_row[column - 1].split(" [")[0] + " [")
    assert record["x_expert_paired_low"] < record["x_expert"] < record["x_expert_paired_high"]
    category = next(iter(expert.categories))
    assert record[f"x_expert_{category}_paired_low"] <= record[f"x_expert_{category}"]
    elsewhere = evaluate(scene_bank, "random", "test", 200, 1)  # other episodes than the Expert's
    table = ablation_table(ablation, {"expert": [expert], "random": [elsewhere] * 3}, expert)
    assert table.rows[1][column] == "n/a" and "x_expert_paired_low" not in table.records[1]


def test_runs_evaluated_on_other_episodes_are_refused(tmp_path, scene_bank):
    ablation = spec(tmp_path)
    expert = evaluate(scene_bank, "expert", "test", 200, 0)
    other = evaluate(scene_bank, "expert", "test", 150, 0)
    with pytest.raises(ConfigError, match="base: its runs were evaluated on other episodes"):
        ablation_table(ablation, {"base": [expert, other]}, expert)


def test_a_row_with_a_baseline_gets_its_paired_difference_from_it(tmp_path, scene_bank):
    ablation = spec(
        tmp_path,
        f"  expert: {{config: {CONFIG}}}\n  random: {{config: {CONFIG}, baseline: expert}}\n",
    )
    expert = evaluate(scene_bank, "expert", "test", 200, 0)
    random = evaluate(scene_bank, "random", "test", 200, 0)
    table = ablation_table(ablation, {"expert": [expert] * 3, "random": [random] * 3}, expert)
    expert_row, random_row = table.rows
    assert table.header[-1] == "reward - baseline row [95 % CI, paired]"
    assert expert_row[-1] == "-" and random_row[-1].endswith(" vs expert")
    record = table.records[1]
    difference = random.overall.reward_mean - expert.overall.reward_mean
    assert record["reward_minus_baseline"] == pytest.approx(difference)
    assert record["reward_minus_baseline_low"] < difference < record["reward_minus_baseline_high"]
    assert random_row[-1].startswith(f"{difference:+.2f} [")
    other = evaluate(scene_bank, "random", "test", 200, 1)  # other episodes, the same count
    with pytest.raises(ConfigError, match="random: its runs and its baseline expert's were"):
        ablation_table(ablation, {"expert": [expert], "random": [other]}, expert)


def test_the_ordering_table_steps_from_the_baseline_through_its_offline_stage_to_the_row(
    tmp_path, scene_bank
):
    ablation = spec(
        tmp_path,
        f"  expert: {{config: {CONFIG}}}\n  random: {{config: {CONFIG}, baseline: expert}}\n",
    )
    expert = evaluate(scene_bank, "expert", "test", 200, 0)
    oracle = evaluate(scene_bank, "oracle", "test", 200, 0)
    random = evaluate(scene_bank, "random", "test", 200, 0)
    by_stem = {
        "test": {"expert": [oracle] * 3, "random": [random] * 3},
        "test_offline": {"expert": [expert] * 3, "random": [random] * 3},
        "train_heldout": {"expert": [oracle], "random": [random]},  # no offline stage: no row
    }
    table = ordering_table(ablation, by_stem)
    assert len(table.rows) == 1 and table.rows[0][:3] == ("test", "random", "expert")
    record = table.records[0]
    best, middle, worst = (r.overall.reward_mean for r in (oracle, expert, random))
    steps = {
        "baseline_minus_offline": best - middle,
        "offline_minus_row": middle - worst,
        "baseline_minus_row": best - worst,
    }
    for key, difference in steps.items():
        assert record[key] == pytest.approx(difference)
        assert record[f"{key}_low"] < difference < record[f"{key}_high"]
    assert table.rows[0][3].startswith(f"{steps['baseline_minus_offline']:+.2f} [")
    by_stem["test_offline"]["expert"] = []  # the baseline's offline stage not evaluated yet
    table = ordering_table(ablation, by_stem)
    assert table.rows[0][3:5] == ("-", "-") and table.records[0]["offline_minus_row"] is None
    assert not ordering_table(spec(tmp_path), by_stem).rows  # no row names a baseline


@pytest.mark.parametrize(
    ("compare", "message"),
    [
        ("  absent: {ablation: configs/ablation/quickstart.yaml, row: oracle-teacher}\n",
         r"compare.absent: 'absent' is not a row of this file: name one of \['base'\]"),
        ("  base: {ablation: configs/ablation/absent.yaml, row: oracle-teacher}\n",
         "compare.base.ablation configs/ablation/absent.yaml does not exist"),
        ("  base: {ablation: configs/ablation/quickstart.yaml, row: oracle-techer}\n",
         r"compare.base.row 'oracle-techer' is not a row of configs/ablation/quickstart.yaml"),
    ],
)
def test_a_bad_comparison_is_refused_naming_it(tmp_path, compare, message):
    with pytest.raises(ConfigError, match=message):
        spec(tmp_path, extra=f"compare:\n{compare}")


def write_manifest(root: Path, tiny_dataset: Path, **splits: int) -> Path:
    """A dataset folder holding only the tiny dataset's manifest with other split sizes: all
    that the comparison reads to tell two worlds' plans apart."""
    manifest = json.loads((tiny_dataset / "manifest.json").read_text())
    world = load_world_config("configs/world/tiny.yaml")
    world = dataclasses.replace(world, splits=SplitSizes(**splits))
    manifest["world"]["splits"] = splits
    manifest["world_hash"] = world.scene_hash()
    root.mkdir()
    (root / "manifest.json").write_text(json.dumps(manifest))
    return root


def test_rows_of_another_file_are_compared_where_both_worlds_hold_the_protocols_plans(
    tmp_path, scene_bank, tiny_dataset
):
    wide = write_manifest(tmp_path / "wide", tiny_dataset, train=3, val=1, test=1)
    other_file = tmp_path / "other.yaml"
    other_file.write_text(
        f"dataset: {tiny_dataset}\nexperiment: other\nlevers:\n  base: {{config: {CONFIG}}}\n"
    )
    text = (
        f"dataset: {wide}\nexperiment: lever-test\nlevers:\n  wide: {{config: {CONFIG}}}\n"
        f"compare:\n  wide: {{ablation: {other_file}, row: base}}\n"
    )
    ablation = load_ablation(write(tmp_path, text))
    oracle = evaluate(scene_bank, "oracle", "test", 200, 0)
    expert = evaluate(scene_bank, "expert", "test", 200, 0)
    heldout = evaluate(scene_bank, "expert", "train-heldout", 200, 0)
    mine = {"test": {"wide": [oracle] * 3}, "train_heldout": {"wide": [heldout]}}
    theirs = {"test": {"base": [expert] * 3}, "train_heldout": {"base": [heldout]}}
    others = {"wide": (load_ablation(other_file), theirs)}
    table = comparison_table(ablation, mine, others)
    test_row, heldout_row = table.rows
    difference = oracle.overall.reward_mean - expert.overall.reward_mean
    assert test_row[:3] == ("test", "wide", f"base ({other_file})")
    assert test_row[3].startswith(f"{difference:+.2f} [")
    record = table.records[0]
    assert record["difference_low"] < difference < record["difference_high"]
    # other training plans: the paper's protocol plays other episodes, so it is not compared
    assert heldout_row[3] == "n/a: other train plans" and "difference" not in table.records[1]


def test_the_command_names_a_missing_ablation_file_in_one_line(tmp_path, capsys):
    code = main(["ablation", "--config", str(tmp_path / "absent.yaml"), "--out", str(tmp_path)])
    error = capsys.readouterr().err.strip()
    assert code == 2 and error.startswith("error: ") and "absent.yaml" in error
    assert len(error.splitlines()) == 1


def test_the_rtg_table_gives_each_targets_reward_over_seeds_and_how_many_seeds_rise(tmp_path):
    ablation = spec(tmp_path)
    targets = [2.0, 6.0, 10.0]
    rising = curve_matrix(
        "rising", [{2.0: 1.0, 6.0: 2.0, 10.0: 3.0}, {10.0: 4.0, 2.0: 1.0, 6.0: 2.0}], targets
    )
    flat = curve_matrix("flat", [{2.0: 2.0, 6.0: 2.5, 10.0: 2.5}], targets)
    drops = {"rising": [0.0, 1.0]}  # the second seed has a step down beyond noise
    table = rtg_table(ablation, targets, {"rising": rising, "flat": flat}, drops)
    assert table.header[2:5] == ("R = 2", "R = 6", "R = 10")
    assert table.rows[0] == (
        "rising",
        "2/3",
        "1.00 ± 0.00 (2/3 seeds)",
        "2.00 ± 0.00 (2/3 seeds)",
        "3.50 ± 0.71 (2/3 seeds)",
        "1.00 ± 0.00 (2/3 seeds)",
        "2/2",
        "1/2",
    )
    assert table.rows[1][-2:] == ("0/1", "-")  # 6 -> 10 does not rise; no rtg/drops logged
    assert table.records[0]["dropping_seeds"] == 1 and table.records[1]["dropping_seeds"] is None
    assert table.records[0]["val_reward_10"] == pytest.approx(3.5)
    with pytest.raises(ConfigError, match="other targets than the ablation's other fits"):
        curve_matrix("odd", [{2.0: 1.0, 8.0: 1.0}], targets)
    np.testing.assert_array_equal(rising[1], [1.0, 2.0, 4.0])


def test_the_diagnostics_table_gives_each_metrics_range_over_seeds(tmp_path):
    ablation = spec(tmp_path)
    metrics = {
        "two": [
            {"generalisation_gap": 0.5, "val/x_expert": 1.1, "rtg/val_reward_2": 1.0},
            {"generalisation_gap": 0.1, "val/x_expert": 1.3},
        ],
        "none logged": [{"test/reward_mean": 2.0}],
    }
    table = diagnostics_table(ablation, metrics)
    assert table.header[2:5] == ("`train_plans/x_expert`", "`val/x_expert`", "`generalisation_gap`")
    assert table.rows == (("two", "2/3", "-", "1.10 to 1.30", "0.10 to 0.50", "-", "-"),)
    assert table.records[0]["generalisation_gap"] == pytest.approx(0.3)


def test_the_command_runs_each_fit_once_and_writes_a_table_per_protocol_and_the_rtg_curves(
    tmp_path, tiny_dataset, capsys
):
    levers = "  tiny: {config: configs/experiment/tiny.yaml}\n"
    extra = f"tracking_root: {tmp_path / 'mlruns'}\n"
    text = f"dataset: {tiny_dataset}\nexperiment: e2e\nseeds: [0]\n{extra}levers:\n{levers}"
    config = write(tmp_path, text)
    out = tmp_path / "out"
    assert main(["ablation", "--config", str(config), "--out", str(out)]) == 0
    table = (out / "ablation.md").read_text()
    assert "| tiny | 1/1 |" in table and "Expert on the same 20 test episodes" in table
    heldout = (out / "ablation_train_heldout.md").read_text()
    assert "| tiny | 1/1 |" in heldout and "20 train-heldout episodes" in heldout
    assert "| tiny | 1/1 |" in (out / "ablation_test_offline.md").read_text()
    curves = (out / "rtg_curve.md").read_text()
    assert "| tiny | 1/1 |" in curves and "R = 10" in curves
    (row,) = [line for line in curves.splitlines() if line.startswith("| tiny |")]
    assert row.rstrip(" |").rsplit("| ", 1)[-1] in ("0/1", "1/1")  # the fit logged rtg/drops
    assert (out / "rtg_curve.png").stat().st_size > 0
    assert "| tiny | 1/1 |" in (out / "diagnostics.md").read_text()
    capsys.readouterr()
    assert main(["ablation", "--config", str(config), "--out", str(out)]) == 0
    assert "1 of 1 fits finished already; running 0" in capsys.readouterr().out
    ablation = load_ablation(config)
    store, plan = open_ablation_store(ablation), plan_fits(ablation)
    assert len(finished_fits(store, plan, dataset_world_hash(ablation))) == 1
    assert finished_fits(store, plan, "0123456789abcdef") == {}  # not another world's fits
