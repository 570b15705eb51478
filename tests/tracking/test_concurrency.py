"""A fresh embedded store opened by several processes at once: its schema is made once, under a
lock, and every run lands; MLflow's errors reach the user as one line."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from mlflow.exceptions import MlflowException
from sqlalchemy.exc import OperationalError

from activeview.data.storage import read_manifest
from activeview.tracking import (
    LOCK_SUFFIX,
    TrackingConfig,
    TrackingError,
    find_runs,
    log_dataset,
    make_logger,
    open_client,
    resolve_tracking_uri,
    store_lock,
    tracking_errors,
)

REPO = Path(__file__).resolve().parents[2]
# One process of a concurrent start: open the store, join the experiment, log a finished run.
OPEN_AND_LOG = """
import sys
from activeview.tracking import TrackingConfig, make_logger
logger = make_logger(TrackingConfig(root=sys.argv[1], experiment="race"), {"seed": sys.argv[2]})
logger.log_metrics({"x": 1.0})
logger.finalize("success")
"""


def _env() -> dict[str, str]:
    env = {key: value for key, value in os.environ.items() if key != "MLFLOW_TRACKING_URI"}
    return env | {"PYTHONPATH": str(REPO / "src")}


def _locked_elsewhere(lock: Path) -> bool:
    """Whether another open file description holds ``lock`` (flock is per description)."""
    with lock.open("a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(handle, fcntl.LOCK_UN)
        return False


def test_store_lock_is_exclusive_while_held_and_released_after(tmp_path: Path) -> None:
    database = tmp_path / "mlflow.db"
    lock = tmp_path / f"mlflow.db{LOCK_SUFFIX}"
    with store_lock(database):
        assert _locked_elsewhere(lock)
    assert not _locked_elsewhere(lock)
    with pytest.raises(RuntimeError), store_lock(database):
        raise RuntimeError("a failing schema migration")
    assert not _locked_elsewhere(lock)


def test_a_second_holder_waits_for_the_first(tmp_path: Path) -> None:
    database = tmp_path / "mlflow.db"
    order: list[str] = []
    entered = threading.Event()

    def second() -> None:
        entered.set()
        with store_lock(database):
            order.append("second")

    with store_lock(database):
        thread = threading.Thread(target=second)
        thread.start()
        entered.wait(5)
        thread.join(0.3)  # it must still be waiting on the lock
        order.append("first")
    thread.join(5)
    assert order == ["first", "second"]


def test_opening_an_embedded_store_waits_for_its_lock(tmp_path: Path) -> None:
    database = tmp_path / "mlflow.db"
    opened: list[str] = []
    with store_lock(database):
        thread = threading.Thread(
            target=lambda: opened.append(open_client(f"sqlite:///{database}").tracking_uri)
        )
        thread.start()
        thread.join(0.5)
        assert opened == [] and not database.exists()  # no schema is made while another holds it
    thread.join(60)
    assert opened == [f"sqlite:///{database}"] and database.is_file()


@pytest.mark.slow
def test_processes_opening_a_fresh_store_together_all_log_their_runs(tmp_path: Path) -> None:
    root = tmp_path / "mlruns"
    starts = [
        subprocess.Popen(
            [sys.executable, "-c", OPEN_AND_LOG, str(root), str(seed)],
            env=_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for seed in range(4)
    ]
    outputs = [process.communicate(timeout=300)[0] for process in starts]
    assert [process.returncode for process in starts] == [0] * 4, outputs[-1][-2000:]
    uri, _ = resolve_tracking_uri(TrackingConfig(root=str(root)))
    runs = find_runs(uri, "race")
    assert sorted(run.tags["seed"] for run in runs) == ["0", "1", "2", "3"]
    assert {run.status for run in runs} == {"FINISHED"}


@pytest.mark.slow
def test_fits_started_together_on_a_fresh_store_all_finish(tiny_dataset, tmp_path, tiny_args):
    root = tmp_path / "mlruns"
    quick = ["--online", "null", "--trainer.max_epochs", "1", "--evaluation", "null"]
    command = [sys.executable, "-m", "activeview.cli.main", "fit"]
    fits = [
        subprocess.Popen(
            [*command, *tiny_args(tiny_dataset, root), *quick, "--seed_everything", str(seed)],
            env=_env() | {"OMP_NUM_THREADS": "1"},
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for seed in range(3)
    ]
    outputs = [process.communicate(timeout=600)[0] for process in fits]
    assert [process.returncode for process in fits] == [0] * 3, outputs[-1][-2000:]
    runs = find_runs(f"sqlite:///{root / 'mlflow.db'}", "tiny", finished_only=False)
    assert sorted(run.tags["seed"] for run in runs) == ["0", "1", "2"]
    assert {run.status for run in runs} == {"FINISHED"}


def test_mlflow_and_sqlalchemy_errors_become_one_line() -> None:
    for error in (
        MlflowException("Run 'abc' not found\nand a second line"),
        OperationalError("INSERT ...", {}, Exception("database is locked")),
    ):
        with pytest.raises(TrackingError) as caught, tracking_errors("sqlite:///x/mlflow.db"):
            raise error
        message = str(caught.value)
        assert "\n" not in message and "sqlite:///x/mlflow.db" in message


def test_an_unsupported_scheme_is_one_line_naming_the_supported_ones(tmp_path: Path) -> None:
    with pytest.raises(TrackingError) as caught:
        make_logger(TrackingConfig(uri="foo://bar", root=str(tmp_path)), {})
    message = str(caught.value)
    assert "\n" not in message and "'foo'" in message
    assert "sqlite://" in message and "http://" in message


def test_a_broken_store_is_a_tracking_error_not_a_traceback(tmp_path: Path) -> None:
    database = tmp_path / "mlflow.db"
    database.write_bytes(b"not a database" * 100)
    with pytest.raises(TrackingError, match="mlflow.db"):
        find_runs(f"sqlite:///{database}", "any")


def test_recording_a_dataset_input_waits_for_the_stores_lock(tiny_dataset, tmp_path: Path) -> None:
    # Two fits starting together used to race to insert the same dataset row (UNIQUE failed).
    database = tmp_path / "mlflow.db"
    client = open_client(f"sqlite:///{database}")
    run_id = client.create_run(client.create_experiment("inputs")).info.run_id
    manifest = read_manifest(tiny_dataset)
    done: list[bool] = []
    with store_lock(database):
        thread = threading.Thread(
            target=lambda: done.append(
                log_dataset((client, run_id), tiny_dataset, manifest) is None
            )
        )
        thread.start()
        thread.join(0.5)
        assert done == []  # the input is not written while another process holds the lock
    thread.join(60)
    assert done == [True] and len(client.get_run(run_id).inputs.dataset_inputs) == 1
