"""The reproduction runner's parts that need no training: reference reports, fit commands."""

from __future__ import annotations

import json

from activeview.study.presets import PlannedRun
from activeview.study.reproduce import (
    Store,
    error_line,
    fit_command_line,
    run_config_hash,
    run_name,
    threads_per_worker,
)


def test_the_fit_command_logs_to_the_reproductions_experiment(tmp_path):
    config = tmp_path / "dqn.yaml"
    config.write_text("seed_everything: 0\n")
    run = PlannedRun("dqn", "kitchen", 1, "rgb+depth+target+class", config, ("--a", "1"))
    store = Store("sqlite:///x.db", "exp", "1", tmp_path)
    command = fit_command_line(run, store)
    assert command[1:4] == ["-m", "activeview.cli.main", "fit"]
    assert command[4:8] == ["--config", str(config), "--a", "1"]
    assert command[-8:-1] == [
        *("--tracking.root", str(tmp_path)),
        *("--tracking.experiment", "exp"),
        *("--tracking.run_name", "dqn/kitchen/seed1"),
        "--tracking.tags",
    ]
    tags = json.loads(command[-1])
    assert tags == {"study": "", "run_config": run_config_hash(run)}


def test_the_config_hash_ignores_the_dataset_path_but_not_the_config(tmp_path):
    config = tmp_path / "dqn.yaml"
    config.write_text("seed_everything: 0\n")
    run = PlannedRun("dqn", "kitchen", 1, "depth", config, ("--data.dataset", "/a", "--x", "1"))
    moved = PlannedRun("dqn", "kitchen", 1, "depth", config, ("--data.dataset", "/b", "--x", "1"))
    changed = PlannedRun("dqn", "kitchen", 1, "depth", config, ("--data.dataset", "/a", "--x", "2"))
    assert run_config_hash(run) == run_config_hash(moved) != run_config_hash(changed)
    before = run_config_hash(run)
    config.write_text("seed_everything: 1\n")
    assert run_config_hash(run) != before


def test_run_names_say_what_the_run_is_and_differ_by_observation():
    full = PlannedRun("dqn", "kitchen", 1, "rgb+depth+target+class")
    ablated = PlannedRun("dqn", "kitchen", 1, "depth+target+class")
    assert run_name(full) == "dqn/kitchen/seed1"
    assert run_name(ablated) == "dqn/kitchen/seed1/depth+target+class"


def test_a_failed_runs_reason_is_its_last_error_line(tmp_path):
    log = tmp_path / "run.log"
    log.write_text("Seed set to 0\nerror: invalid experiment config: boom\n\n")
    assert error_line(log) == "error: invalid experiment config: boom"
    log.write_text("Killed\n")
    assert error_line(log) == "Killed"


def test_workers_share_the_cores():
    assert threads_per_worker(1) >= threads_per_worker(2) >= 1
    assert threads_per_worker(10_000) == 1
