"""The reproduction runner's parts that need no training: reference reports, fit commands."""

from __future__ import annotations

from pathlib import Path

from activeview.study.presets import PlannedRun
from activeview.study.reproduce import (
    Store,
    error_line,
    fit_command_line,
    threads_per_worker,
)


def test_the_fit_command_logs_to_the_reproductions_experiment(tmp_path):
    run = PlannedRun("dqn", "kitchen", 1, "rgb+depth+target+class", Path("dqn.yaml"), ("--a", "1"))
    store = Store("sqlite:///x.db", "exp", "1", tmp_path)
    command = fit_command_line(run, store)
    assert command[1:4] == ["-m", "activeview.cli.main", "fit"]
    assert command[4:8] == ["--config", "dqn.yaml", "--a", "1"]
    assert command[-6:] == [
        *("--tracking.root", str(tmp_path)),
        *("--tracking.experiment", "exp"),
        *("--tracking.run_name", "dqn-kitchen-seed1-rgb+depth+target+class"),
    ]


def test_a_failed_runs_reason_is_its_last_error_line(tmp_path):
    log = tmp_path / "run.log"
    log.write_text("Seed set to 0\nerror: invalid experiment config: boom\n\n")
    assert error_line(log) == "error: invalid experiment config: boom"
    log.write_text("Killed\n")
    assert error_line(log) == "Killed"


def test_workers_share_the_cores():
    assert threads_per_worker(1) >= threads_per_worker(2) >= 1
    assert threads_per_worker(10_000) == 1
