"""Tracking store resolution, fast failures, and a logged run's content read back from MLflow."""

from __future__ import annotations

import json
import shutil
import socket
import threading
import time
from collections import OrderedDict
from collections.abc import Iterator
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest
from matplotlib.figure import Figure
from mlflow.tracking import MlflowClient
from mlflow.tracking._tracking_service import utils as tracking_utils
from mlflow.utils.validation import MAX_PARAM_VAL_LENGTH

from activeview import tracking
from activeview.tracking import (
    TrackingConfig,
    TrackingError,
    category_tag,
    check_reachable,
    ensure_experiment,
    find_runs,
    flatten_params,
    git_state,
    log_file,
    log_json,
    log_params,
    log_plot,
    log_text,
    make_logger,
    open_client,
    resolve_tracking_uri,
    run_tags,
)


@pytest.fixture(autouse=True)
def _no_tracking_env(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The root of one embedded store for the whole module (creating its tables takes ~3 s)."""
    root = tmp_path_factory.mktemp("mlruns")
    uri, _ = resolve_tracking_uri(TrackingConfig(uri=None, root=str(root)))
    MlflowClient(uri).search_experiments()
    return root


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


# --- Store resolution ---------------------------------------------------------------------------


def test_default_store_is_sqlite_inside_root_with_artifacts_beside(tmp_path: Path) -> None:
    root = tmp_path / "runs"
    uri, artifacts = resolve_tracking_uri(TrackingConfig(root=str(root)))
    assert uri == f"sqlite:///{root.resolve()}/mlflow.db"
    assert artifacts == (root / "artifacts").resolve().as_uri()
    assert (root / "artifacts").is_dir()


def test_environment_overrides_default_and_explicit_uri_overrides_environment(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("MLFLOW_TRACKING_URI", "http://tracking.example:5000")
    root = tmp_path / "runs"
    assert resolve_tracking_uri(TrackingConfig(root=str(root))) == (
        "http://tracking.example:5000",
        None,
    )
    assert not root.exists()

    explicit = f"sqlite:///{tmp_path}/team/store.db"
    uri, artifacts = resolve_tracking_uri(TrackingConfig(uri=explicit, root=str(root)))
    assert uri == explicit
    assert artifacts == (tmp_path / "team" / "artifacts").as_uri()


def test_store_under_a_file_is_refused_with_the_fix(tmp_path: Path) -> None:
    blocker = tmp_path / "blocker"
    blocker.write_text("")
    with pytest.raises(TrackingError, match="set tracking.root to a writable folder"):
        resolve_tracking_uri(TrackingConfig(root=str(blocker / "mlruns")))
    with pytest.raises(TrackingError, match="is not a folder"):
        check_reachable(f"sqlite:///{blocker}/mlflow.db", timeout_s=1.0)


# --- Tracking servers ---------------------------------------------------------------------------


def test_closed_port_fails_fast_naming_the_server_and_the_fix() -> None:
    uri = f"http://127.0.0.1:{_free_port()}"
    start = time.monotonic()
    with pytest.raises(TrackingError) as error:
        check_reachable(uri, timeout_s=1.0)
    assert time.monotonic() - start < 1.0 + 2.0
    message = str(error.value)
    assert uri in message and "unreachable" in message
    assert "unset MLFLOW_TRACKING_URI" in message and "\n" not in message


def test_silent_server_times_out_before_a_logger_is_made() -> None:
    # The kernel accepts the connection (backlog) but nothing ever answers.
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(8)
        uri = f"http://127.0.0.1:{silent.getsockname()[1]}"
        start = time.monotonic()
        with pytest.raises(TrackingError, match="unreachable"):
            make_logger(TrackingConfig(uri=uri, timeout_s=0.5), tags={})
        assert time.monotonic() - start < 0.5 + 2.0


@dataclass
class _Server:
    uri: str
    status: list[int]  # the status the next answers give
    paths: list[str]


@pytest.fixture
def server() -> Iterator[_Server]:
    state = _Server(uri="", status=[200], paths=[])

    class Handler(BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802 (http.server's naming)
            state.paths.append(self.path)
            self.send_response(state.status[0])
            self.send_header("Content-Type", "application/json")
            self.end_headers()
            self.wfile.write(b"{}")

        def log_message(self, *args: object) -> None:
            pass

    httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=httpd.serve_forever, args=(0.05,), daemon=True)
    thread.start()
    state.uri = f"http://127.0.0.1:{httpd.server_address[1]}/"
    yield state
    httpd.shutdown()
    httpd.server_close()


@pytest.mark.parametrize(("status", "accepted"), [(200, True), (401, True), (503, False)])
def test_answering_server_is_accepted_unless_it_fails(
    server: _Server, status: int, accepted: bool
) -> None:
    server.status[0] = status
    if accepted:
        check_reachable(server.uri, timeout_s=2.0)
    else:
        with pytest.raises(TrackingError, match=f"unreachable \\(HTTP {status}\\)"):
            check_reachable(server.uri, timeout_s=2.0)
    assert server.paths == ["/api/2.0/mlflow/experiments/search?max_results=1"]


def test_server_without_the_mlflow_api_is_named_as_such(server: _Server) -> None:
    server.status[0] = 404
    with pytest.raises(TrackingError, match="does not serve the MLflow REST API"):
        check_reachable(server.uri, timeout_s=2.0)


# --- A run's content, logged and read back ------------------------------------------------------


def draw_loss(path: Path) -> Path:
    figure = Figure(figsize=(2, 2))
    figure.add_subplot().plot([0, 1], [1, 0.5])
    figure.savefig(path)
    return path


def test_logged_run_reads_back_exactly(
    store: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    workdir = tmp_path / "cwd"
    workdir.mkdir()
    monkeypatch.chdir(workdir)
    note = tmp_path / "note.txt"
    note.write_text("best checkpoint: epoch 3\n")
    tags = {"method": "dt", "category": "all", "observation": "rgb+target", "seed": "0"}
    params = flatten_params({"model": {"dt": {"n_layer": 3}}, "long": "x" * 7000})
    config = TrackingConfig(root=str(store), experiment="roundtrip", run_name="dt-seed0")

    logger = make_logger(config, tags)
    logger.log_metrics({"train/loss": 1.0}, step=0)
    logger.log_metrics({"train/loss": 0.5, "val/return": 2.5}, step=1)
    log_params(logger, params)
    log_json(logger, {"return": 2.5, "per_category": {"kitchen": 1.5}}, "eval/test.json")
    log_plot(logger, draw_loss, "figures/loss.png")
    log_file(logger, note, "notes")
    logger.finalize("success")

    uri, _ = resolve_tracking_uri(config)
    (run,) = find_runs(uri, "roundtrip", metric_keys=["train/loss"])
    assert run.status == "FINISHED" and run.name == "dt-seed0"
    assert run.tags == tags
    assert run.params == {"model.dt.n_layer": "3", "long": "x" * MAX_PARAM_VAL_LENGTH}
    assert run.metrics == {"train/loss": 0.5, "val/return": 2.5}
    assert run.history == {"train/loss": ((0, 1.0), (1, 0.5))}
    assert run.artifacts == ("eval/test.json", "figures/loss.png", "notes/note.txt")

    run_dir = store / "artifacts" / run.run_id / "artifacts"
    assert run.artifact_uri == run_dir.as_uri()
    assert json.loads((run_dir / "eval" / "test.json").read_text())["per_category"] == {
        "kitchen": 1.5
    }
    assert (run_dir / "figures" / "loss.png").read_bytes().startswith(b"\x89PNG")
    assert list(workdir.iterdir()) == []  # nothing written into the working directory


def test_a_moved_store_reads_and_writes_its_artifacts_in_its_new_place(
    mlflow_root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    uri, artifacts = resolve_tracking_uri(TrackingConfig(root=str(mlflow_root)))
    client = open_client(uri)
    experiment = ensure_experiment(client, "moving", artifacts)
    run_id = client.create_run(experiment).info.run_id
    log_text((client, run_id), "before the move\n", "notes/before.txt")
    client.set_terminated(run_id, "FINISHED")

    moved = tmp_path / "elsewhere" / "mlruns"
    shutil.move(mlflow_root, moved)
    # A moved store is opened by a later process; MLflow caches each run's artifact place.
    monkeypatch.setattr(tracking_utils, "_artifact_repos_cache", OrderedDict())
    new_uri, new_artifacts = resolve_tracking_uri(TrackingConfig(root=str(moved)))
    (run,) = find_runs(new_uri, "moving")
    assert run.artifact_uri.startswith(new_artifacts) and run.artifacts == ("notes/before.txt",)
    client = open_client(new_uri)
    assert client.get_experiment(experiment).artifact_location.startswith(new_artifacts)
    local = client.download_artifacts(run_id, "notes/before.txt", str(tmp_path))
    assert Path(local).read_text() == "before the move\n"
    log_text((client, run_id), "after\n", "notes/after.txt")
    assert (moved / "artifacts" / run_id / "artifacts" / "notes" / "after.txt").is_file()


def test_find_runs_returns_finished_runs_unless_asked(store: Path) -> None:
    config = TrackingConfig(root=str(store), experiment="search")
    uri, artifacts = resolve_tracking_uri(config)
    client = MlflowClient(uri)
    experiment = client.create_experiment("search", artifact_location=artifacts)
    done = client.create_run(experiment, tags={"method": "dt"}).info.run_id
    client.set_terminated(done, "FINISHED")
    running = client.create_run(experiment, tags={"method": "dt"}).info.run_id
    client.create_run(experiment, tags={"method": "bc"})

    finished = find_runs(uri, "search", "tags.method = 'dt'")
    assert [(run.run_id, run.status) for run in finished] == [(done, "FINISHED")]
    every = find_runs(uri, "search", "tags.method = 'dt'", finished_only=False)
    assert [(run.run_id, run.status) for run in every] == [(done, "FINISHED"), (running, "RUNNING")]
    with pytest.raises(TrackingError, match="no experiment 'missing'"):
        find_runs(uri, "missing")


def test_an_experiment_made_by_a_parallel_run_is_joined_not_an_error(store: Path) -> None:
    uri, artifacts = resolve_tracking_uri(TrackingConfig(root=str(store)))

    class Racing(MlflowClient):
        """Another process creates the experiment between the first lookup and the create."""

        raced = False

        def get_experiment_by_name(self, name: str):
            if not self.raced:
                self.raced = True
                MlflowClient(uri).create_experiment(name, artifact_location=artifacts)
                return None
            return super().get_experiment_by_name(name)

    joined = ensure_experiment(Racing(uri), "raced", artifacts)
    assert joined == MlflowClient(uri).get_experiment_by_name("raced").experiment_id
    assert ensure_experiment(MlflowClient(uri), "raced", artifacts) == joined


def test_reading_a_store_that_does_not_exist_fails(tmp_path: Path) -> None:
    with pytest.raises(TrackingError, match="no MLflow store"):
        find_runs(f"sqlite:///{tmp_path}/mlflow.db", "activeview")
    assert not (tmp_path / "mlflow.db").exists()


# --- Params and tags ----------------------------------------------------------------------------


def test_flatten_params_dots_nested_keys_and_stringifies() -> None:
    config = {
        "model": {"dt": {"n_layer": 3, "dropout": 0.1}, "name": None},
        "trainer": {
            "callbacks": [{"class_path": "x.Y", "init_args": {"every": 2}}],
            "devices": [0, 1],
        },
        "empty": {},
        "tracking": TrackingConfig(),
    }
    assert flatten_params(config) == {
        "model.dt.n_layer": "3",
        "model.dt.dropout": "0.1",
        "model.name": "None",
        "trainer.callbacks.0.class_path": "x.Y",
        "trainer.callbacks.0.init_args.every": "2",
        "trainer.devices": "[0, 1]",
        "empty": "{}",
        "tracking.uri": "None",
        "tracking.root": "mlruns",
        "tracking.experiment": "activeview",
        "tracking.run_name": "None",
        "tracking.timeout_s": "5.0",
        "tracking.tags": "{}",
        "tracking.log_model": "True",
    }


def test_run_tags_name_the_run_and_the_code_version() -> None:
    tags = run_tags("dt", ["kitchen", "bathroom"], "rgb+depth+target", seed=3)
    assert set(tags) == {"method", "category", "observation", "seed", "git_commit", "git_dirty"}
    assert tags["category"] == "bathroom,kitchen" and tags["seed"] == "3"
    assert len(tags["git_commit"]) == 40 and tags["git_dirty"] in ("true", "false")


def test_category_tag_is_all_for_none_or_every_category() -> None:
    assert category_tag(None) == category_tag([]) == "all"
    assert category_tag(["living_room", "kitchen", "bedroom", "bathroom"]) == "all"
    with pytest.raises(ValueError, match="'garage' is not a room category"):
        category_tag(["garage"])


def test_git_state_is_unknown_outside_a_checkout(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("GIT_CEILING_DIRECTORIES", str(tmp_path.parent))
    assert git_state(tmp_path) == ("unknown", "unknown")
    monkeypatch.setattr(tracking, "_PACKAGE_DIR", tmp_path)
    tags = run_tags("dt", [], "rgb", seed=0)
    assert tags["git_commit"] == tags["git_dirty"] == "unknown"
