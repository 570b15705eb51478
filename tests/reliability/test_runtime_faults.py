"""Signals, killed processes and a wrong store during ``activeview fit``: nothing is taken for
finished, nothing stays RUNNING for good, and a resume continues the same run.

The in-process tests run the tiny experiment (target encoder only) and send the signal from a
callback; the subprocess ones (slow) signal a real ``activeview fit`` from outside.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from fault_callbacks import SignalAt  # beside this file: pytest puts its folder on sys.path
from mlflow.tracking import MlflowClient

import activeview.cli.fit as fit_module
from activeview.cli.main import main
from activeview.study import launchers
from activeview.study.presets import PlannedRun
from activeview.tracking import HOST_TAG, PID_TAG, find_runs, mark_stale_runs
from activeview.training.checkpoints import checkpoint_meta

REPO = Path(__file__).resolve().parents[2]
OLD_CHECKPOINT = Path(__file__).parents[1] / "fixtures" / "dt_tiny_v0.1.0.ckpt"


def store(root: Path) -> str:
    return f"sqlite:///{root / 'mlflow.db'}"


@pytest.fixture
def first_callbacks(monkeypatch) -> list:
    """Callbacks put first into the trainer of the next ``fit``, before Lightning's own."""
    first: list = []
    build = fit_module.build_cli

    def capture(args):
        cli = build(args)
        cli.trainer.callbacks[:0] = first
        first.clear()
        return cli

    monkeypatch.setattr(fit_module, "build_cli", capture)
    return first


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_saves_last_ckpt_marks_the_run_killed_and_exits_non_zero(
    signum, code, tiny_dataset, mlflow_root, tiny_args, target_only, first_callbacks, capsys
):
    base = [*tiny_args(tiny_dataset, mlflow_root), *target_only, "--evaluation", "null"]
    first_callbacks.append(SignalAt(signum, epoch=1, batch=0))
    handlers = [signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT)]
    assert main(["fit", *base]) == code
    err = capsys.readouterr().err.strip().splitlines()
    (run,) = find_runs(store(mlflow_root), "tiny", finished_only=False)
    last = mlflow_root / "checkpoints" / run.run_id / "last.ckpt"
    name = signal.Signals(signum).name
    assert err[-1] == (
        f"stopped: training stopped by {name} at epoch 1, step 4: resume with --ckpt_path {last}"
    )
    assert not any("Traceback" in line for line in err)
    assert run.status == "KILLED"
    assert checkpoint_meta(last)["run_id"] == run.run_id
    assert torch.load(last, weights_only=True)["global_step"] == 4  # the batch it stopped after
    assert [signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGINT)] == handlers

    assert main(["fit", *base, "--ckpt_path", str(last)]) == 0
    (resumed,) = find_runs(store(mlflow_root), "tiny", finished_only=False)
    assert (resumed.run_id, resumed.status) == (run.run_id, "FINISHED")


def test_reproduce_counts_a_stopped_fit_as_not_finished(tmp_path, monkeypatch) -> None:
    # What a stopped `activeview fit` does to its parent: the stop line, then exit 143.
    line = "stopped: training stopped by SIGTERM at epoch 1, step 4: resume with --ckpt_path x"
    stopped_fit = [sys.executable, "-c", f"import sys; print({line!r}); sys.exit(143)"]
    monkeypatch.setattr(launchers, "fit_command_line", lambda run, store: stopped_fit)
    run = PlannedRun("dt-offline", "bathroom", 0, "target", config=Path("dt.yaml"))
    store = launchers.Store("sqlite:///unused", "exp", "0", tmp_path)
    outcome = launchers.run_fit_process(run, store, tmp_path, threads=1)
    assert (outcome.status, outcome.reason) == ("failed", f"exit code 143: {line}")


def test_runs_of_dead_processes_on_this_host_are_marked_killed(mlflow_root) -> None:
    client = MlflowClient(store(mlflow_root))
    experiment = client.create_experiment("stale")
    gone = subprocess.Popen(["true"])
    gone.wait()  # reaped: its pid names no process
    host = socket.gethostname()
    runs = {
        "dead": {PID_TAG: str(gone.pid), HOST_TAG: host},
        "alive": {PID_TAG: str(os.getpid()), HOST_TAG: host},
        "elsewhere": {PID_TAG: str(gone.pid), HOST_TAG: f"not-{host}"},
        "untagged": {},
    }
    ids = {
        name: client.create_run(experiment, tags=tags).info.run_id for name, tags in runs.items()
    }
    finished = client.create_run(experiment, tags=runs["dead"]).info.run_id
    client.set_terminated(finished, "FINISHED")

    assert mark_stale_runs(client, experiment) == [ids["dead"]]
    status = {name: client.get_run(run_id).info.status for name, run_id in ids.items()}
    assert status == {
        "dead": "KILLED",
        "alive": "RUNNING",
        "elsewhere": "RUNNING",
        "untagged": "RUNNING",
    }
    assert client.get_run(finished).info.status == "FINISHED"


def test_resuming_into_a_store_without_the_run_is_one_line(
    tiny_dataset, mlflow_root, tiny_args, capsys
) -> None:
    run_id = checkpoint_meta(OLD_CHECKPOINT)["run_id"]
    args = [*tiny_args(tiny_dataset, mlflow_root), "--ckpt_path", str(OLD_CHECKPOINT)]
    assert main(["fit", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith(f"error: the tracking store sqlite:///{mlflow_root}")
    assert f"has no run {run_id}, which the checkpoint continues" in err[0]


# --- Real processes, signalled from outside ----------------------------------------------------


def fit_process(args: list[str], beacon: Path, delay_s: float) -> subprocess.Popen:
    command = [sys.executable, "-m", "activeview.cli.main", "fit", *args]
    command += [
        "--trainer.callbacks+=fault_callbacks.Beacon",
        f"--trainer.callbacks.path={beacon}",
        f"--trainer.callbacks.delay_s={delay_s}",
    ]
    path = os.pathsep.join([str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, "PYTHONPATH": path, "OMP_NUM_THREADS": "1"}
    env.pop("MLFLOW_TRACKING_URI", None)
    return subprocess.Popen(
        command, env=env, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def finish(process: subprocess.Popen) -> None:
    """Wait for a fit that must succeed (reading its pipes, which could fill and block it)."""
    _, err = process.communicate(timeout=600)
    assert process.returncode == 0, err[-3000:]


def wait_for_epoch(beacon: Path, epoch: int, process: subprocess.Popen, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        seen = beacon.read_text().split() if beacon.is_file() else []
        if seen and int(seen[0]) >= epoch:  # empty while the beacon is being written
            return
        assert process.poll() is None, process.communicate()[1][-3000:]
        time.sleep(0.05)
    process.kill()
    raise AssertionError(f"the fit did not reach epoch {epoch} in {timeout_s} s")


@pytest.mark.slow
def test_sigterm_from_outside_exits_143_with_a_killed_run_and_last_ckpt(
    tiny_dataset, mlflow_root, tmp_path, tiny_args, target_only
) -> None:
    beacon = tmp_path / "beacon"
    args = [*tiny_args(tiny_dataset, mlflow_root), *target_only, "--evaluation", "null"]
    process = fit_process(args, beacon, delay_s=0.5)
    wait_for_epoch(beacon, 1, process, timeout_s=300)
    sent = time.monotonic()
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    seconds = time.monotonic() - sent
    print(f"SIGTERM to exit: {seconds:.2f} s")
    assert process.returncode == 143, err[-3000:]
    assert err.strip().splitlines()[-1].startswith("stopped: training stopped by SIGTERM")
    assert "Traceback" not in err
    (run,) = find_runs(store(mlflow_root), "tiny", finished_only=False)
    assert run.status == "KILLED"
    assert (mlflow_root / "checkpoints" / run.run_id / "last.ckpt").is_file()


@pytest.mark.slow
def test_kill_9_in_the_online_stage_then_resume_equals_the_uninterrupted_run(
    tiny_dataset, mlflow_root, tmp_path, tiny_args, target_only
) -> None:
    args = [*tiny_args(tiny_dataset, mlflow_root), *target_only, "--evaluation", "null"]
    whole = fit_process([*args, "--tracking.experiment", "whole"], tmp_path / "w", delay_s=0.0)
    finish(whole)

    # Killed in epoch 2, the second online epoch: last.ckpt holds epoch 1 and two rollouts.
    beacon = tmp_path / "beacon"
    killed = fit_process([*args, "--tracking.experiment", "resumed"], beacon, delay_s=0.5)
    wait_for_epoch(beacon, 2, killed, timeout_s=300)
    killed.send_signal(signal.SIGKILL)
    killed.communicate(timeout=60)
    (run,) = find_runs(store(mlflow_root), "resumed", finished_only=False)
    assert run.status == "RUNNING"  # nothing could mark it
    last = mlflow_root / "checkpoints" / run.run_id / "last.ckpt"

    # The next fit marks the stale run KILLED; the resume sets it RUNNING, then FINISHED.
    again = fit_process(
        [*args, "--tracking.experiment", "resumed", "--ckpt_path", str(last)], beacon, 0.0
    )
    finish(again)
    (reference,) = find_runs(store(mlflow_root), "whole")
    (resumed,) = find_runs(store(mlflow_root), "resumed")
    assert resumed.run_id == run.run_id
    directory = mlflow_root / "checkpoints"
    first = torch.load(directory / reference.run_id / "last.ckpt", weights_only=True)
    second = torch.load(directory / resumed.run_id / "last.ckpt", weights_only=True)
    assert first["global_step"] == second["global_step"]
    assert first["state_dict"].keys() == second["state_dict"].keys()
    assert all(
        torch.equal(first["state_dict"][k], second["state_dict"][k]) for k in first["state_dict"]
    )


@pytest.mark.slow
def test_a_kill_9_run_is_marked_killed_by_the_next_fit(
    tiny_dataset, mlflow_root, tmp_path, tiny_args, target_only
) -> None:
    beacon = tmp_path / "beacon"
    args = [*tiny_args(tiny_dataset, mlflow_root), *target_only, "--evaluation", "null"]
    killed = fit_process(args, beacon, delay_s=0.5)
    wait_for_epoch(beacon, 0, killed, timeout_s=300)
    killed.send_signal(signal.SIGKILL)
    killed.communicate(timeout=60)
    (stale,) = find_runs(store(mlflow_root), "tiny", finished_only=False)
    assert stale.status == "RUNNING"
    next_fit = fit_process([*args, "--trainer.max_epochs", "1", "--online", "null"], beacon, 0.0)
    finish(next_fit)
    status = {
        r.run_id: r.status for r in find_runs(store(mlflow_root), "tiny", finished_only=False)
    }
    assert status.pop(stale.run_id) == "KILLED"
    assert list(status.values()) == ["FINISHED"]
