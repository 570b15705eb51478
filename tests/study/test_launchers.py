"""The launchers' parts that need no training: fit commands, GPU pinning, the job array."""

from __future__ import annotations

import json
import subprocess
import threading
from pathlib import Path
from types import SimpleNamespace

import pytest

import activeview.study.launchers as launchers
from activeview.study.launchers import (
    LocalLauncher,
    Outcome,
    SlurmConfig,
    Store,
    SubmititLauncher,
    error_line,
    fit_command_line,
    make_launcher,
    submission_parameters,
    threads_per_worker,
    visible_gpus,
    worker_gpus,
)
from activeview.study.presets import PlannedRun, run_config_hash
from activeview.utils.errors import ConfigError

DQN = Path(__file__).resolve().parents[2] / "configs" / "experiment" / "dqn.yaml"


def planned(seed: int) -> PlannedRun:
    return PlannedRun("dqn", "kitchen", seed, "target+class", DQN, ())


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


def test_a_failed_runs_reason_is_its_last_error_line(tmp_path):
    log = tmp_path / "run.log"
    log.write_text("Seed set to 0\nerror: invalid experiment config: boom\n\n")
    assert error_line(log) == "error: invalid experiment config: boom"
    log.write_text("Killed\n")
    assert error_line(log) == "Killed"


def test_workers_share_the_cores():
    assert threads_per_worker(1) >= threads_per_worker(2) >= 1
    assert threads_per_worker(10_000) == 1


def test_workers_take_the_gpus_round_robin():
    assert worker_gpus(3, ("0", "1")) == ["0", "1", "0"]
    assert worker_gpus(2, ("3", "1", "2")) == ["3", "1"]
    assert worker_gpus(2, ()) == [None, None]


def test_pinning_needs_several_visible_gpus_or_an_explicit_list():
    assert visible_gpus(None, 0, {}) == ()
    assert visible_gpus(None, 1, {}) == ()  # one GPU: every worker on it, as before
    assert visible_gpus(None, 2, {}) == ("0", "1")
    # Devices already restricted by the caller keep their names (indices of the physical GPUs).
    assert visible_gpus(None, 2, {"CUDA_VISIBLE_DEVICES": "2, 5"}) == ("2", "5")
    assert visible_gpus([1], 4, {}) == ("1",)


def record_envs(monkeypatch, parties: int) -> list[str | None]:
    """Fake fit subprocesses recording their ``CUDA_VISIBLE_DEVICES``, ``parties`` at a time."""
    seen, lock = [], threading.Lock()
    together = threading.Barrier(parties, timeout=10)

    def fake_run(command, stdout, stderr, env):
        with lock:
            seen.append(env.get("CUDA_VISIBLE_DEVICES"))
        together.wait()
        return subprocess.CompletedProcess(command, 0)

    monkeypatch.setattr(launchers.subprocess, "run", fake_run)
    return seen


def test_each_fit_subprocess_runs_on_its_workers_gpu(monkeypatch, tmp_path):
    seen = record_envs(monkeypatch, parties=2)  # both workers busy at once
    store = Store("sqlite:///x.db", "exp", "1", tmp_path)
    fits = [planned(seed) for seed in range(4)]
    outcomes = list(LocalLauncher(2, ("0", "1")).launch(fits, store, tmp_path))
    assert all(outcome.status == "finished" for outcome in outcomes)
    # The two fits running at once are on the two GPUs, each time.
    assert sorted(seen[:2]) == sorted(seen[2:]) == ["0", "1"]


def test_without_gpus_to_pin_the_inherited_devices_stay(monkeypatch, tmp_path):
    seen = record_envs(monkeypatch, parties=1)
    monkeypatch.setenv("CUDA_VISIBLE_DEVICES", "7")
    store = Store("sqlite:///x.db", "exp", "1", tmp_path)
    list(LocalLauncher(1).launch([planned(0)], store, tmp_path))
    assert seen == ["7"]


class FakeExecutor:
    """Records what the launcher submits; its jobs end at once with the function's result."""

    def __init__(self, folder: Path, cluster: str) -> None:
        self.folder, self.cluster, self.parameters, self.arrays = folder, cluster, {}, []

    def update_parameters(self, **parameters) -> None:
        self.parameters |= parameters

    def map_array(self, function, *iterables):
        self.arrays.append(list(zip(*iterables, strict=True)))
        self.jobs = [FakeJob(str(index), function) for index in range(len(iterables[0]))]
        return self.jobs


class FakeJob:
    def __init__(self, job_id: str, function) -> None:
        self.job_id, self.function = job_id, function
        self.paths = SimpleNamespace(stderr=f"/logs/{job_id}_0_log.err")

    def done(self) -> bool:
        return self.job_id != "2"  # job 2 runs until cancelled

    def cancel(self, check: bool) -> None:
        self.cancelled = True

    def result(self) -> Outcome:
        if self.job_id == "1":
            raise RuntimeError("Job (task=0) failed during processing with trace:\nTIMEOUT")
        return Outcome(planned(0), "finished", 1.0)


def test_the_fits_are_one_job_array_with_the_presets_slurm_settings(tmp_path):
    config = SlurmConfig(
        partition="gpu",
        time_min=90,
        cpus_per_task=8,
        gpus_per_task=1,
        array_parallelism=3,
        setup=("source .venv/bin/activate",),
    )
    executors = []

    def make(folder, cluster):
        executors.append(FakeExecutor(folder, cluster))
        return executors[-1]

    launcher = SubmititLauncher(config, tmp_path / "jobs", "activeview-exp", make, poll_s=0)
    store = Store("http://head:5000", "exp", "1", tmp_path)
    fits = [planned(0), planned(1)]
    outcomes = list(launcher.launch(fits, store, tmp_path / "logs"))

    (executor,) = executors
    assert (executor.folder, executor.cluster) == (tmp_path / "jobs", "slurm")
    assert executor.parameters == {
        "name": "activeview-exp",
        "timeout_min": 90,
        "nodes": 1,
        "tasks_per_node": 1,
        "cpus_per_task": 8,
        "gpus_per_node": 1,
        "slurm_partition": "gpu",
        "slurm_array_parallelism": 3,
        "slurm_setup": ["source .venv/bin/activate"],
    }
    # One array, one job per fit, each a fit subprocess with the job's cores as threads.
    assert executor.arrays == [[(fit, store, tmp_path / "logs", 8) for fit in fits]]
    assert [o.status for o in outcomes] == ["finished", "failed"]
    assert outcomes[1].run == planned(1)
    assert outcomes[1].reason == "job 1: Job (task=0) failed during processing with trace:"
    assert outcomes[1].log == Path("/logs/1_0_log.err")


def test_an_interrupted_wait_cancels_the_jobs_still_running(tmp_path):
    executors = []

    def make(folder, cluster):
        executors.append(FakeExecutor(folder, cluster))
        return executors[-1]

    launcher = SubmititLauncher(SlurmConfig(), tmp_path, "n", make, poll_s=0)
    store = Store("http://head:5000", "exp", "1", tmp_path)
    waiting = launcher.launch([planned(0), planned(1), planned(2)], store, tmp_path)
    assert [next(waiting).status, next(waiting).status] == ["finished", "failed"]
    jobs = executors[0].jobs
    assert not any(hasattr(job, "cancelled") for job in jobs)
    waiting.close()  # what Ctrl-C in the consumer does to the generator
    assert [hasattr(job, "cancelled") for job in jobs] == [False, False, True]


def test_unset_slurm_settings_are_left_to_the_cluster():
    parameters = submission_parameters(SlurmConfig(), "n")
    assert "slurm_partition" not in parameters and "mem_gb" not in parameters
    assert "slurm_setup" not in parameters


def test_slurm_with_the_embedded_store_names_the_tracking_server_fix(tmp_path):
    store = Store(f"sqlite:///{tmp_path}/mlflow.db", "exp", "1", tmp_path)
    with pytest.raises(ConfigError, match="cannot share the store") as error:
        make_launcher("submitit", 1, None, SlurmConfig(), store, tmp_path)
    message = str(error.value)
    assert "\n" not in message and "MLFLOW_TRACKING_URI=http://<host>:5000" in message
    assert "mlflow server --backend-store-uri" in message
    # Local processes share this machine's disk; a server serves every node.
    local = make_launcher("submitit", 1, None, SlurmConfig(executor="local"), store, tmp_path)
    assert local.config.executor == "local" and local.folder == tmp_path / "submitit"
    server = Store("http://head:5000", "exp", "1", tmp_path)
    assert isinstance(
        make_launcher("submitit", 1, None, SlurmConfig(), server, tmp_path), SubmititLauncher
    )
