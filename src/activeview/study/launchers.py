"""How a reproduction's fits run: local subprocesses, or the jobs of a SLURM array via submitit.

A launcher takes the planned fits and yields each one's :class:`Outcome` as it ends. Both run
every fit as the same ``activeview fit`` subprocess (:func:`run_fit_process`), logging to the
same MLflow experiment:

- ``local`` (the default): ``workers`` subprocesses at a time on this machine, each pinned to
  one GPU round-robin (``CUDA_VISIBLE_DEVICES``) when there are several;
- ``submitit``: one job array through `submitit <https://github.com/facebookincubator/submitit>`_,
  one job per fit, ``slurm.array_parallelism`` at a time. Jobs on other nodes cannot share a
  local SQLite file, so on SLURM the store must be a tracking server (``MLFLOW_TRACKING_URI``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from queue import Queue
from typing import Any, Protocol
from urllib.parse import urlparse

from mlflow.tracking import MlflowClient

from activeview.study.presets import PlannedRun, SlurmConfig, run_config_hash, run_name
from activeview.utils.errors import ConfigError

_LOG_TAIL = 40  # lines of a failed run's log searched for its error
_SERVER_HINT = (
    "start a tracking server (mlflow server --backend-store-uri sqlite:///mlruns/mlflow.db "
    "--host 0.0.0.0 --port 5000) and set MLFLOW_TRACKING_URI=http://<host>:5000"
)


@dataclass(frozen=True)
class Outcome:
    run: PlannedRun
    status: str  # "finished" or "failed"
    seconds: float
    reason: str = ""
    log: Path | None = None


@dataclass(frozen=True)
class Store:
    """The MLflow store and experiment of a reproduction."""

    uri: str
    experiment: str
    experiment_id: str
    root: Path  # tracking root passed to fits (checkpoints go under it)
    study: str = ""  # the study tag of every run: <preset>/<experiment>

    @property
    def client(self) -> MlflowClient:
        return MlflowClient(self.uri)

    @property
    def embedded(self) -> bool:
        """A SQLite or file store: only processes that see this machine's disk can share it."""
        return urlparse(self.uri).scheme in ("", "file", "sqlite")


class Launcher(Protocol):
    def describe(self) -> str:
        """How the fits will run, for the reproduction's first line."""
        ...

    def launch(self, fits: Sequence[PlannedRun], store: Store, logs: Path) -> Iterator[Outcome]:
        """Run every fit; yield each one's outcome as it ends."""
        ...


# --- One fit ------------------------------------------------------------------------------------


def fit_command_line(run: PlannedRun, store: Store) -> list[str]:
    """The ``activeview fit`` command line of a planned run, logging to ``store``."""
    assert run.config is not None
    tags = {"study": store.study, "run_config": run_config_hash(run)}
    return [
        sys.executable,
        "-m",
        "activeview.cli.main",
        "fit",
        *("--config", str(run.config)),
        *run.args,
        *("--tracking.root", str(store.root)),
        *("--tracking.experiment", store.experiment),
        *("--tracking.run_name", run_name(run)),
        *("--tracking.tags", json.dumps(tags, sort_keys=True)),
    ]


def run_fit_process(
    run: PlannedRun, store: Store, logs: Path, threads: int, gpu: str | None = None
) -> Outcome:
    """One ``activeview fit`` subprocess, its output in ``logs/<label>.log``; ``gpu`` (a
    ``CUDA_VISIBLE_DEVICES`` entry) pins it to one device, None leaves the devices alone."""
    started = time.perf_counter()
    log = logs / f"{run.label}.log"
    env = {**os.environ, "OMP_NUM_THREADS": str(threads), "MKL_NUM_THREADS": str(threads)}
    if gpu is not None:
        env["CUDA_VISIBLE_DEVICES"] = gpu
    with log.open("w") as output:
        done = subprocess.run(
            fit_command_line(run, store), stdout=output, stderr=subprocess.STDOUT, env=env
        )
    seconds = time.perf_counter() - started
    if done.returncode == 0:
        return Outcome(run, "finished", seconds, log=log)
    return Outcome(run, "failed", seconds, f"exit code {done.returncode}: {error_line(log)}", log)


def error_line(log: Path) -> str:
    """The last line of a failed run's log that reports the error (else its last line)."""
    lines = [line.strip() for line in log.read_text(errors="replace").splitlines()[-_LOG_TAIL:]]
    lines = [line for line in lines if line]
    errors = [line for line in lines if "error" in line.lower()]
    return (errors or lines or ["no output"])[-1]


# --- Local subprocesses -------------------------------------------------------------------------


def threads_per_worker(workers: int) -> int:
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, (cores or 1) // workers)


def visible_gpus(
    requested: Sequence[int] | None, count: int, environ: Mapping[str, str]
) -> tuple[str, ...]:
    """The devices to pin workers to: ``requested`` if given, else the ``count`` devices this
    process sees (named as its ``CUDA_VISIBLE_DEVICES`` names them) when there are several;
    () = pin nothing."""
    if requested is not None:
        return tuple(str(gpu) for gpu in requested)
    inherited = environ.get("CUDA_VISIBLE_DEVICES")
    names = [name.strip() for name in inherited.split(",")] if inherited else None
    devices = tuple(names[:count] if names else (str(index) for index in range(count)))
    return devices if len(devices) > 1 else ()


def worker_gpus(workers: int, gpus: Sequence[str]) -> list[str | None]:
    """Worker ``i``'s device: ``gpus`` round-robin; None for every worker when there are none."""
    return [gpus[index % len(gpus)] if gpus else None for index in range(workers)]


@dataclass(frozen=True)
class LocalLauncher:
    """``workers`` fit subprocesses at a time, worker ``i`` on ``gpus[i % len(gpus)]``."""

    workers: int
    gpus: tuple[str, ...] = ()

    def describe(self) -> str:
        on = f" on GPUs {','.join(self.gpus)}" if self.gpus else ""
        return f"{self.workers} worker(s) x {threads_per_worker(self.workers)} thread(s){on}"

    def launch(self, fits: Sequence[PlannedRun], store: Store, logs: Path) -> Iterator[Outcome]:
        threads = threads_per_worker(self.workers)
        # Each fit holds its worker slot's device while it runs, so the fits running at once
        # are always spread over the GPUs round-robin, whichever finish first.
        free: Queue[str | None] = Queue()
        for gpu in worker_gpus(self.workers, self.gpus):
            free.put(gpu)

        def run(fit: PlannedRun) -> Outcome:
            gpu = free.get()
            try:
                return run_fit_process(fit, store, logs, threads, gpu)
            finally:
                free.put(gpu)

        with ThreadPoolExecutor(max_workers=self.workers) as pool:
            for future in as_completed([pool.submit(run, fit) for fit in fits]):
                yield future.result()


# --- A SLURM job array through submitit ---------------------------------------------------------


def submission_parameters(config: SlurmConfig, name: str) -> dict[str, Any]:
    """The ``AutoExecutor.update_parameters`` of the job array: one task per job, one node."""
    parameters = {
        "name": name,
        "timeout_min": config.time_min,
        "nodes": 1,
        "tasks_per_node": 1,
        "cpus_per_task": config.cpus_per_task,
        "gpus_per_node": config.gpus_per_task,
        "mem_gb": config.mem_gb,
        "slurm_partition": config.partition,
        "slurm_array_parallelism": config.array_parallelism,
        "slurm_setup": list(config.setup) or None,
    }
    return {key: value for key, value in parameters.items() if value is not None}


def auto_executor(folder: Path, cluster: str) -> Any:
    """submitit's executor of ``cluster`` ("slurm" or "local"), its files under ``folder``."""
    try:
        import submitit
    except ImportError:
        raise ConfigError(
            "--launcher submitit needs the submitit package: pip install 'activeview[slurm]'"
        ) from None
    return submitit.AutoExecutor(folder=folder, cluster=cluster)


@dataclass(frozen=True)
class SubmititLauncher:
    """Every fit as one job of a job array; each job runs :func:`run_fit_process`."""

    config: SlurmConfig
    folder: Path
    name: str  # the jobs' name in squeue
    make_executor: Callable[[Path, str], Any] = auto_executor
    poll_s: float = 10.0  # how often job states are read (sacct on SLURM)

    def describe(self) -> str:
        where = f"partition {self.config.partition}" if self.config.partition else "SLURM"
        where = "local processes" if self.config.executor == "local" else where
        return (
            f"a submitit job array on {where}, {self.config.array_parallelism} job(s) at once "
            f"x {self.config.cpus_per_task} CPU(s) x {self.config.gpus_per_task} GPU(s) "
            f"(job files in {self.folder})"
        )

    def launch(self, fits: Sequence[PlannedRun], store: Store, logs: Path) -> Iterator[Outcome]:
        if not fits:
            return
        executor = self.make_executor(self.folder, self.config.executor)
        executor.update_parameters(**submission_parameters(self.config, self.name))
        count, threads = len(fits), self.config.cpus_per_task
        started = time.perf_counter()
        jobs = executor.map_array(
            run_fit_process, fits, [store] * count, [logs] * count, [threads] * count
        )
        pending = {job.job_id: (job, fit) for job, fit in zip(jobs, fits, strict=True)}
        try:
            while pending:
                for job_id, (job, fit) in list(pending.items()):
                    if job.done():
                        del pending[job_id]
                        yield job_outcome(job, fit, time.perf_counter() - started)
                if pending:
                    time.sleep(self.poll_s)
        finally:
            # Interrupted (Ctrl-C): no job left running, or a rerun would train its fit twice.
            for job, _ in pending.values():
                job.cancel(check=False)


def job_outcome(job: Any, fit: PlannedRun, seconds: float) -> Outcome:
    """The fit's outcome, or why its job ended without one (cancelled, out of time, lost)."""
    try:
        return job.result()
    except Exception as error:  # submitit raises several kinds, all carrying the job's end
        lines = [line for line in str(error).splitlines() if line.strip()] or [type(error).__name__]
        return Outcome(
            fit, "failed", seconds, f"job {job.job_id}: {lines[0]}", Path(job.paths.stderr)
        )


def make_launcher(
    launcher: str,
    workers: int,
    gpus: Sequence[int] | None,
    slurm: SlurmConfig,
    store: Store,
    out: Path,
) -> Launcher:
    """The preset's launcher; SLURM with the embedded store is refused before anything runs."""
    if launcher == "local":
        count = _cuda_device_count() if gpus is None else 0
        return LocalLauncher(workers, visible_gpus(gpus, count, os.environ))
    if slurm.executor != "local" and store.embedded:
        raise ConfigError(
            f"--launcher submitit runs fits on other nodes, which cannot share the store "
            f"{store.uri}: {_SERVER_HINT}"
        )
    folder = Path(slurm.log_folder) if slurm.log_folder else out / "submitit"
    name = f"activeview-{store.experiment}"
    poll_s = 1.0 if slurm.executor == "local" else 10.0
    return SubmititLauncher(slurm, folder.resolve(), name, poll_s=poll_s)


def _cuda_device_count() -> int:
    import torch  # only the local launcher asks, and only once

    return torch.cuda.device_count()
