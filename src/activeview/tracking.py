"""Where training runs are recorded (MLflow), and how their content is written and read back.

The store is an explicit ``TrackingConfig.uri``, else ``$MLFLOW_TRACKING_URI`` (a team's tracking
server), else the embedded default: the SQLite store ``<root>/mlflow.db`` with artifacts in
``<root>/artifacts`` (MLflow 3 refuses plain ``./mlruns`` file stores unless
``MLFLOW_ALLOW_FILE_STORE=true``, and its own default ``./mlflow.db`` depends on the cwd).

A tracking server is probed with a short timeout before any MLflow call, because MLflow's client
retries a dead server for minutes (``MLFLOW_HTTP_REQUEST_MAX_RETRIES`` = 7 with backoff, each
request up to ``MLFLOW_HTTP_REQUEST_TIMEOUT`` = 120 s). Once the probe passes those retries are
left alone on purpose: a server restart in the middle of a long run should stall logging, not
kill the training; set the two variables to fail faster instead.

Only training, study and CLI code import this module: models know nothing of MLflow.
"""

from __future__ import annotations

import dataclasses
import fcntl
import importlib.metadata
import json
import os
import socket
import sqlite3
import subprocess
import tempfile
import urllib.error
import urllib.request
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any
from urllib.parse import urlparse
from urllib.request import url2pathname

import mlflow
import mlflow.pytorch
from lightning.pytorch.loggers import MLFlowLogger
from mlflow.data.dataset_source_registry import resolve_dataset_source
from mlflow.data.meta_dataset import MetaDataset
from mlflow.entities import DatasetInput, InputTag, Param, Run
from mlflow.exceptions import MlflowException
from mlflow.models import infer_signature
from mlflow.protos.databricks_pb2 import (
    RESOURCE_ALREADY_EXISTS,
    RESOURCE_DOES_NOT_EXIST,
    ErrorCode,
)
from mlflow.tracking import MlflowClient
from mlflow.utils.mlflow_tags import MLFLOW_DATASET_CONTEXT
from mlflow.utils.validation import MAX_PARAM_VAL_LENGTH, MAX_PARAMS_TAGS_PER_BATCH
from sqlalchemy.exc import SQLAlchemyError

from activeview.utils.errors import ConfigError, UserError
from activeview.world.catalog import CATEGORIES

EMBEDDED_DB = "mlflow.db"
LOCK_SUFFIX = ".lock"  # mlflow.db.lock beside the database serialises creating its schema
ROOT_RECORD = "store_root"  # beside the database: the artifact root its URIs were written for
# Stores MLflow's client opens: SQLAlchemy databases (a driver may follow, postgresql+psycopg2),
# tracking servers, file stores (only with MLFLOW_ALLOW_FILE_STORE=true) and Databricks.
SUPPORTED_SCHEMES = (
    "sqlite",
    "postgresql",
    "mysql",
    "mssql",
    "http",
    "https",
    "file",
    "databricks",
)
ARTIFACTS_DIR = "artifacts"
# The MLflow UI opens an experiment by its kind; without it, on the GenAI tracing page.
EXPERIMENT_KIND = {"mlflow.experimentKind": "custom_model_development"}
FULL_OBSERVATION = "rgb+depth+target+class"  # left out of run names: the paper's default
# The REST call MLflow's client itself makes first; GET works on every MLflow server version.
PROBE_PATH = "/api/2.0/mlflow/experiments/search"
_PACKAGE_DIR = Path(__file__).resolve().parent
_GIT_TIMEOUT_S = 10.0
# The process that records a run, so a run left RUNNING by a killed process can be told apart.
PID_TAG = "pid"
HOST_TAG = "host"

RunHandle = MLFlowLogger | tuple[MlflowClient, str]


class TrackingError(UserError):
    """A tracking store problem; the one-line message names the store and the fix."""


@dataclass(frozen=True)
class TrackingConfig:
    """Where, and under which names, a training run is recorded."""

    uri: str | None = None  # None: $MLFLOW_TRACKING_URI, else the SQLite store under root
    root: str = "mlruns"  # the embedded store's folder
    experiment: str = "activeview"
    run_name: str | None = None  # None: what the run is, e.g. dt-online-expert/kitchen/seed0
    timeout_s: float = 5.0  # how long a tracking server may take to answer the probe
    tags: dict[str, str] = dataclasses.field(default_factory=dict)  # extra run tags (study, ...)
    log_model: bool = True  # log the trained network as an MLflow model (``model/``)


@dataclass(frozen=True)
class RunRecord:
    """What a run holds, as read back from the store."""

    run_id: str
    experiment_id: str
    name: str
    status: str  # RUNNING, SCHEDULED, FINISHED, FAILED or KILLED
    tags: dict[str, str]  # the run's own tags; MLflow's mlflow.* tags are in system_tags
    system_tags: dict[str, str]
    params: dict[str, str]
    metrics: dict[str, float]  # latest value of every metric
    history: dict[str, tuple[tuple[int, float], ...]]  # (step, value) of requested metrics
    artifacts: tuple[str, ...]  # every artifact file, relative to the run's root, sorted
    artifact_uri: str


# --- Store resolution ---------------------------------------------------------------------------


def resolve_tracking_uri(config: TrackingConfig) -> tuple[str, str | None]:
    """The tracking uri, and the artifact location to give experiments created in it.

    A local SQLite store keeps its artifacts in ``artifacts/`` beside the database; servers
    choose their own (None). Creates the store's folders when needed.
    """
    uri = config.uri or os.environ.get("MLFLOW_TRACKING_URI") or None
    if uri is None:
        # Absolute, so the store does not move with the working directory.
        uri = f"sqlite:///{Path(config.root).resolve() / EMBEDDED_DB}"
    database = _sqlite_path(uri)
    if database is None:
        return uri, None
    artifacts = database.parent.resolve() / ARTIFACTS_DIR
    _make_dir(artifacts, uri)
    return uri, artifacts.as_uri()


def check_reachable(uri: str, timeout_s: float) -> None:
    """Fail fast, with the fix, when runs could not be logged to ``uri``."""
    scheme = check_scheme(uri)
    if scheme in ("http", "https"):
        _probe_server(uri, timeout_s)
        return
    database = _sqlite_path(uri)
    if database is not None:
        _check_writable(database.parent, uri)
    elif scheme in ("", "file"):
        _check_writable(_nearest_existing(_file_store_path(uri)), uri)


def check_scheme(uri: str) -> str:
    """The scheme of ``uri`` ("" for a plain path), refused unless MLflow can open it."""
    scheme = urlparse(uri).scheme
    if scheme.split("+", 1)[0] not in ("", *SUPPORTED_SCHEMES):
        raise TrackingError(
            f"tracking uri {uri} has the unsupported scheme {scheme!r}: use one of "
            f"{', '.join(f'{name}://' for name in SUPPORTED_SCHEMES)}, or unset it for mlruns/"
        )
    return scheme


def open_client(uri: str) -> MlflowClient:
    """A client of ``uri``; an embedded store's schema is created or migrated under its lock.

    MLflow creates and migrates a SQLite schema on the first client of a process, and two
    processes doing it at once break the store for good ("_alembic_tmp_... already exists").
    Later clients in the process reuse the store MLflow caches per uri, so one locked first use
    per process is enough.
    """
    database = _sqlite_path(uri)
    with tracking_errors(uri):
        if database is None:
            return MlflowClient(uri)
        with store_lock(database):
            relocate_artifacts(database)
            client = MlflowClient(uri)
            _root_record(database).write_text(_artifact_root(database) + "\n")
            return client


def relocate_artifacts(database: Path) -> int:
    """Point an embedded store's artifact locations at its folder's place now; the rows changed.

    MLflow records absolute artifact URIs (``file:///<root>/artifacts/<run>/...``), so a store
    whose folder was moved or copied would still read and write the old place. The root they
    were written for is kept beside the database (``store_root``); when it differs from the
    current one, every artifact column of the store is rewritten, old prefix for new. Call it
    under :func:`store_lock`.
    """
    record = _root_record(database)
    if not database.is_file() or not record.is_file():
        return 0
    old, new = record.read_text().strip(), _artifact_root(database)
    if old == new:
        return 0
    changed = 0
    with sqlite3.connect(database) as connection:
        for table, column in _artifact_columns(connection):
            cursor = connection.execute(
                f'UPDATE "{table}" SET "{column}" = ? || substr("{column}", ?) '
                f'WHERE substr("{column}", 1, ?) = ?',
                (new, len(old) + 1, len(old), old),
            )
            changed += cursor.rowcount
    return changed


def _artifact_columns(connection: sqlite3.Connection) -> list[tuple[str, str]]:
    """(table, column) of every text column holding artifact locations (``artifact_*``)."""
    query = "SELECT name FROM sqlite_master WHERE type = 'table'"
    tables = [row[0] for row in connection.execute(query)]
    return [
        (table, column[1])
        for table in tables
        for column in connection.execute(f'PRAGMA table_info("{table}")')
        if column[1].startswith("artifact_")
    ]


def _root_record(database: Path) -> Path:
    return database.with_name(ROOT_RECORD)


def _artifact_root(database: Path) -> str:
    return (database.parent.resolve() / ARTIFACTS_DIR).as_uri()


@contextmanager
def store_lock(database: Path) -> Iterator[None]:
    """Hold the exclusive lock of the SQLite store ``database`` (``<database>.lock``).

    ``flock`` is released by the kernel when its holder dies, so a killed run never leaves the
    store locked.
    """
    lock = database.with_name(database.name + LOCK_SUFFIX)
    try:
        handle = lock.open("a")
    except OSError as error:
        raise TrackingError(
            f"cannot open the lock {lock} of the tracking store ({error.strerror}): "
            "set tracking.root to a writable folder"
        ) from None
    with handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


@contextmanager
def tracking_errors(uri: str) -> Iterator[None]:
    """MLflow's and SQLAlchemy's errors as one-line TrackingErrors naming the store."""
    try:
        yield
    except (MlflowException, SQLAlchemyError) as error:
        first = str(getattr(error, "message", error)).strip().splitlines() or [type(error).__name__]
        raise TrackingError(
            f"tracking store {uri} failed: {first[0]} (check the uri; an embedded store that "
            "stays broken can be moved aside for a new one)"
        ) from None


def _sqlite_path(uri: str) -> Path | None:
    """The database file of a ``sqlite:///`` uri (relative to the cwd, as SQLAlchemy reads it)."""
    prefix = "sqlite:///"
    if not uri.startswith(prefix):
        return None
    path = uri[len(prefix) :].split("?", 1)[0]
    return None if path in ("", ":memory:") else Path(path)


def _file_store_path(uri: str) -> Path:
    parsed = urlparse(uri)
    return Path(url2pathname(parsed.path)) if parsed.scheme == "file" else Path(uri)


def _nearest_existing(path: Path) -> Path:
    path = path.absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _make_dir(directory: Path, uri: str) -> None:
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise TrackingError(
            f"cannot create {directory} for the tracking store {uri} ({error.strerror}): "
            "set tracking.root to a writable folder, or point MLFLOW_TRACKING_URI elsewhere"
        ) from None


def _check_writable(directory: Path, uri: str) -> None:
    if not directory.is_dir():
        raise TrackingError(
            f"{directory} of the tracking store {uri} is not a folder: create it, "
            "or point tracking.uri / MLFLOW_TRACKING_URI elsewhere"
        )
    try:
        # Trying is the only reliable test: os.access ignores ACLs and read-only mounts.
        with tempfile.TemporaryFile(dir=directory):
            pass
    except OSError as error:
        raise TrackingError(
            f"cannot write to {directory} of the tracking store {uri} ({error.strerror}): "
            "fix its permissions, or point tracking.uri / MLFLOW_TRACKING_URI elsewhere"
        ) from None


def _probe_server(uri: str, timeout_s: float) -> None:
    url = f"{uri.rstrip('/')}{PROBE_PATH}?max_results=1"
    try:
        with urllib.request.urlopen(url, timeout=timeout_s):
            return
    except urllib.error.HTTPError as error:
        error.close()
        if error.code in (401, 403):
            return  # it is there; MLflow's client sends the MLFLOW_TRACKING_* credentials
        if error.code == 404:
            raise TrackingError(
                f"{uri} does not serve the MLflow REST API (HTTP 404 on {PROBE_PATH}): "
                "check the tracking uri, including any path prefix"
            ) from None
        reason = f"HTTP {error.code}"
    except (urllib.error.URLError, OSError, ValueError) as error:
        reason = str(getattr(error, "reason", error))
    raise TrackingError(
        f"MLflow tracking server {uri} is unreachable ({reason}): start it, "
        "or unset MLFLOW_TRACKING_URI to log to the local store mlruns/"
    )


# --- Logger, tags and params --------------------------------------------------------------------


def make_logger(
    config: TrackingConfig, tags: Mapping[str, str], run_id: str | None = None
) -> MLFlowLogger:
    """A Lightning MLFlowLogger on the resolved store, checked to be reachable first.

    ``run_id`` continues an existing run (resuming from a checkpoint) instead of a new one.

    The run itself is created lazily, on the first access to ``logger.experiment`` or
    ``logger.run_id`` (as Lightning does on its first log call). Checkpoints are not logged
    automatically (``log_model=False``): log them with ``log_file``.
    """
    uri, artifact_location = resolve_tracking_uri(config)
    check_reachable(uri, config.timeout_s)
    ensure_experiment(open_client(uri), config.experiment, artifact_location)
    return MLFlowLogger(
        experiment_name=config.experiment,
        run_name=config.run_name or default_run_name(tags),
        tracking_uri=uri,
        tags={**tags, **config.tags},
        log_model=False,
        artifact_location=artifact_location,
        run_id=run_id,
    )


def ensure_experiment(client: MlflowClient, name: str, artifact_location: str | None) -> str:
    """The id of experiment ``name``, created unless it exists; runs started together may race
    to create it, and all of them then join the one that won."""
    with tracking_errors(client.tracking_uri):
        found = client.get_experiment_by_name(name)
        if found is None:
            try:
                return client.create_experiment(
                    name, artifact_location=artifact_location, tags=EXPERIMENT_KIND
                )
            except MlflowException as error:
                if error.error_code != ErrorCode.Name(RESOURCE_ALREADY_EXISTS):
                    raise
            found = client.get_experiment_by_name(name)
        for key, value in EXPERIMENT_KIND.items():  # experiments made before the tag was set
            if found.tags.get(key) != value:
                client.set_experiment_tag(found.experiment_id, key, value)
        return found.experiment_id


def run_tags(
    method: str, categories: Sequence[str] | None, observation: str, seed: int
) -> dict[str, str]:
    """The tags runs are searched by, plus the code version that produced them."""
    commit, dirty = git_state(_PACKAGE_DIR)
    return {
        "method": method,
        "category": category_tag(categories),
        "observation": observation,
        "seed": str(seed),
        "git_commit": commit,
        "git_dirty": dirty,
    }


def default_run_name(tags: Mapping[str, str]) -> str | None:
    """What the run is, from its tags: ``method/category/seed<n>``, plus the observation tag
    unless it is the full one (None without a method tag: MLflow then makes a name up)."""
    if "method" not in tags:
        return None
    name = f"{tags['method']}/{tags.get('category', 'all')}/seed{tags.get('seed', '0')}"
    observation = tags.get("observation", FULL_OBSERVATION)
    return name if observation == FULL_OBSERVATION else f"{name}/{observation}"


def dataset_tags(manifest: Mapping[str, Any]) -> dict[str, str]:
    """The tags that say which world and detector a dataset (its manifest) was built from."""
    return {
        "world_hash": str(manifest["world_hash"]),
        "detector_checksum": str(manifest["detector_checksum"]),
    }


def log_dataset(target: RunHandle, dataset: Path, manifest: Mapping[str, Any]) -> None:
    """Record ``dataset`` as the run's input (MLflow's Dataset column): digest = world hash."""
    source = resolve_dataset_source(str(Path(dataset).resolve()))
    record = MetaDataset(source, name=Path(dataset).name, digest=str(manifest["world_hash"]))
    client, run_id = _client_and_run(target)
    # The entity mlflow.log_input itself logs; the client call needs no active fluent run.
    context = InputTag(key=MLFLOW_DATASET_CONTEXT, value="training")
    database = _sqlite_path(client.tracking_uri)
    # MLflow looks the dataset row up, then inserts it: two fits of one experiment starting
    # together race to insert the same row (a UNIQUE constraint error), so take the store's lock.
    with tracking_errors(client.tracking_uri), (
        store_lock(database) if database is not None else nullcontext()
    ):
        client.log_inputs(run_id, [DatasetInput(record._to_mlflow_entity(), tags=[context])])


def category_tag(categories: Sequence[str] | None) -> str:
    """Categories in catalog order, comma-joined; "all" for none or every one."""
    categories = list(categories or ())
    unknown = [name for name in categories if name not in CATEGORIES]
    if unknown:
        raise ConfigError(
            f"category {unknown[0]!r} is not a room category: use {', '.join(CATEGORIES)}"
        )
    chosen = [name for name in CATEGORIES if name in categories]
    return "all" if len(chosen) in (0, len(CATEGORIES)) else ",".join(chosen)


def git_state(repo: Path) -> tuple[str, str]:
    """(HEAD commit, "true"/"false" for uncommitted changes) of the checkout holding ``repo``.

    Both are "unknown" outside a git checkout or without git. Untracked files count as changes,
    since a new module changes what runs; ignored files (data, mlruns/) do not.
    """
    commit = _git(repo, "rev-parse", "HEAD")
    if commit is None:
        return "unknown", "unknown"
    status = _git(repo, "status", "--porcelain")
    dirty = "unknown" if status is None else str(bool(status.strip())).lower()
    return commit.strip(), dirty


def _git(repo: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(
            ["git", *args], cwd=repo, capture_output=True, text=True, timeout=_GIT_TIMEOUT_S
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout if done.returncode == 0 else None


def flatten_params(config: Mapping[str, Any]) -> dict[str, str]:
    """A nested config as MLflow params: dotted keys, string values cut to MLflow's limit.

    Mappings and dataclasses nest (``model.dt.n_layer``), as do lists holding mappings, by index
    (``trainer.callbacks.0.class_path``); other lists are one value. Pass a jsonargparse
    Namespace as ``namespace.as_dict()``.
    """
    if not isinstance(config, Mapping):
        raise ValueError(f"flatten_params takes a mapping, got {type(config).__name__}")
    flat: dict[str, str] = {}
    for key, value in config.items():
        _flatten(value, str(key), flat)
    return flat


def _flatten(value: Any, key: str, flat: dict[str, str]) -> None:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = {field.name: getattr(value, field.name) for field in dataclasses.fields(value)}
    if isinstance(value, Mapping) and value:
        for name, item in value.items():
            _flatten(item, f"{key}.{name}", flat)
    elif isinstance(value, list | tuple) and any(isinstance(item, Mapping) for item in value):
        for index, item in enumerate(value):
            _flatten(item, f"{key}.{index}", flat)
    else:
        flat[key] = str(value)[:MAX_PARAM_VAL_LENGTH]


def log_params(target: RunHandle, params: Mapping[str, str]) -> None:
    """Log params in MLflow-sized batches.

    Use this rather than ``MLFlowLogger.log_hyperparams``, which cuts values to 250 characters.
    MLflow params are write-once: logging a key again with another value raises.
    """
    client, run_id = _client_and_run(target)
    items = [Param(key, str(value)) for key, value in params.items()]
    with tracking_errors(client.tracking_uri):
        for start in range(0, len(items), MAX_PARAMS_TAGS_PER_BATCH):
            client.log_batch(run_id, params=items[start : start + MAX_PARAMS_TAGS_PER_BATCH])


# --- Runs of killed processes ------------------------------------------------------------------


def process_tags() -> dict[str, str]:
    """The tags naming this process as the one recording a run (see :func:`mark_stale_runs`)."""
    return {PID_TAG: str(os.getpid()), HOST_TAG: socket.gethostname()}


def mark_stale_runs(client: MlflowClient, experiment_id: str) -> list[str]:
    """Mark KILLED the RUNNING runs of this host whose process is gone (a ``kill -9``, a crash
    of the machine); return their ids. Runs of other hosts, or without the tags, are left alone:
    whether their process lives cannot be told from here."""
    host = socket.gethostname()
    stale = []
    for run in client.search_runs([experiment_id], "attributes.status = 'RUNNING'"):
        tags = run.data.tags
        if tags.get(HOST_TAG) == host and not _process_alive(tags.get(PID_TAG, "")):
            client.set_terminated(run.info.run_id, "KILLED")
            stale.append(run.info.run_id)
    return stale


def _process_alive(pid: str) -> bool:
    if not pid.isdigit():
        return True  # not ours to judge
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's process holds the pid
    return True


def reopen_run(client: MlflowClient, run_id: str, uri: str) -> None:
    """Set run ``run_id`` (resumed from its checkpoint) RUNNING again, recorded by this process.

    A store that does not hold it is refused: the checkpoint was written with another store.
    """
    try:
        client.get_run(run_id)
    except MlflowException as error:
        if error.error_code != ErrorCode.Name(RESOURCE_DOES_NOT_EXIST):
            raise
        raise TrackingError(
            f"the tracking store {uri} has no run {run_id}, which the checkpoint continues: "
            "set tracking.root / tracking.uri to the store the run was logged to"
        ) from None
    client.update_run(run_id, status="RUNNING")
    for key, value in process_tags().items():
        client.set_tag(run_id, key, value)


# --- Artifacts ----------------------------------------------------------------------------------


def log_json(target: RunHandle, obj: Any, artifact_path: str) -> None:
    """Write ``obj`` as indented JSON to the run's ``artifact_path`` (e.g. "eval/test.json")."""
    text = json.dumps(obj, indent=2, sort_keys=True, default=_to_builtin) + "\n"
    log_text(target, text, artifact_path)


def log_text(target: RunHandle, text: str, artifact_path: str) -> None:
    """Write ``text`` to the run's ``artifact_path`` (e.g. "config.yaml")."""
    client, run_id = _client_and_run(target)
    directory, name = _split_artifact_path(artifact_path)
    with tempfile.TemporaryDirectory() as tmp:
        local = Path(tmp) / name
        local.write_text(text)
        with tracking_errors(client.tracking_uri):
            client.log_artifact(run_id, str(local), directory)


def log_plot(target: RunHandle, draw: Callable[[Path], Path], artifact_path: str) -> None:
    """Log the PNG that ``draw(path)`` writes, drawn in a scratch directory."""
    directory, name = _split_artifact_path(artifact_path)
    with tempfile.TemporaryDirectory() as tmp:
        log_file(target, draw(Path(tmp) / name), directory)


@contextmanager
def scoped_tracking_uri() -> Iterator[None]:
    """Undo the ``MLFLOW_TRACKING_URI`` that MLFlowLogger exports (``mlflow.set_tracking_uri``).

    Otherwise a later fit in the same process would log to this run's store, not its own.
    """
    before = os.environ.get("MLFLOW_TRACKING_URI")
    try:
        yield
    finally:
        mlflow.set_tracking_uri(before)


def log_file(target: RunHandle, path: str | Path, artifact_dir: str | None = None) -> None:
    """Copy the file ``path`` into the run's ``artifact_dir`` (None: the run's root)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"cannot log {path} as an artifact: it is not a file")
    client, run_id = _client_and_run(target)
    with tracking_errors(client.tracking_uri):
        client.log_artifact(run_id, str(path), artifact_dir)


def log_pytorch_model(
    target: RunHandle, network: Any, inputs: Mapping[str, Any], output: Any, name: str = "model"
) -> None:
    """Log ``network`` (a torch module) as the run's MLflow model ``name``, its signature
    inferred from example ``inputs`` (numpy arrays by key) and their ``output``."""
    client, run_id = _client_and_run(target)
    signature = infer_signature(dict(inputs), output)
    with tracking_errors(client.tracking_uri), _active_run(client, run_id):
        # Pickled: MLflow's traced "pt2" format takes tensors, not the dict a DT batch is.
        mlflow.pytorch.log_model(
            network,
            name=name,
            signature=signature,
            serialization_format="pickle",
            pip_requirements=model_requirements(),
        )


# The pickled network needs activeview's classes and torch, and activeview pins the rest. Naming
# them spares MLflow's inference, which re-imports the model in a subprocess: 11 s of each fit.
MODEL_REQUIREMENTS = ("activeview", "torch", "cloudpickle", "mlflow")


def model_requirements() -> list[str]:
    """``name==version`` of each installed :data:`MODEL_REQUIREMENTS` distribution."""
    pins = []
    for name in MODEL_REQUIREMENTS:
        try:
            pins.append(f"{name}=={importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            continue
    return pins


@contextmanager
def _active_run(client: MlflowClient, run_id: str) -> Iterator[None]:
    """Make ``run_id`` MLflow's active run (the model API has only the fluent form) on the
    client's store, leaving its status as it was (Lightning's logger sets it)."""
    before = os.environ.get("MLFLOW_TRACKING_URI")
    status = client.get_run(run_id).info.status
    mlflow.set_tracking_uri(client.tracking_uri)
    try:
        mlflow.start_run(run_id=run_id)
        try:
            yield
        finally:
            mlflow.end_run(status=status)
    finally:
        mlflow.set_tracking_uri(before)


def _client_and_run(target: RunHandle) -> tuple[MlflowClient, str]:
    if isinstance(target, MLFlowLogger):
        return target.experiment, target.run_id
    client, run_id = target
    return client, run_id


def _split_artifact_path(artifact_path: str) -> tuple[str | None, str]:
    path = PurePosixPath(artifact_path)
    if path.is_absolute() or ".." in path.parts or not path.name:
        raise ValueError(f"artifact path {artifact_path!r} must be relative, like 'eval/test.json'")
    parent = str(path.parent)
    return (None if parent == "." else parent), path.name


def _to_builtin(value: Any) -> Any:
    if hasattr(value, "tolist"):  # numpy arrays and scalars, torch tensors
        return value.tolist()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


# --- Reading runs back --------------------------------------------------------------------------


def find_runs(
    uri: str,
    experiment: str,
    filter_string: str = "",
    metric_keys: Iterable[str] = (),
    finished_only: bool = True,
    timeout_s: float = 5.0,
) -> list[RunRecord]:
    """Runs of ``experiment`` matching an MLflow filter (e.g. "tags.method = 'dt'"), oldest first.

    Only finished runs unless ``finished_only`` is False; each record has its status.
    """
    client = _reader(uri, timeout_s)
    with tracking_errors(uri):
        found = client.get_experiment_by_name(experiment)
        if found is None:
            raise TrackingError(
                f"no experiment {experiment!r} in {uri}: log a run to it first, or check the name"
            )
        clauses = [filter_string, "attributes.status = 'FINISHED'" if finished_only else ""]
        query = " AND ".join(clause for clause in clauses if clause)
        runs: list[Run] = []
        token = None
        while True:
            page = client.search_runs(
                [found.experiment_id],
                query,
                order_by=["attributes.start_time ASC"],
                page_token=token,
            )
            runs.extend(page)
            token = page.token
            if not token:
                break
        keys = tuple(metric_keys)
        return [_record(client, run, keys) for run in runs]


def _reader(uri: str, timeout_s: float) -> MlflowClient:
    if check_scheme(uri) in ("http", "https"):
        _probe_server(uri, timeout_s)
    database = _sqlite_path(uri)
    if database is not None and not database.is_file():
        # MlflowClient would silently create an empty store there.
        raise TrackingError(f"no MLflow store at {database}: check the tracking uri {uri}")
    return open_client(uri)


def _record(client: MlflowClient, run: Run, metric_keys: tuple[str, ...]) -> RunRecord:
    tags = run.data.tags
    history = {}
    for key in metric_keys:
        points = sorted(client.get_metric_history(run.info.run_id, key), key=_step_order)
        history[key] = tuple((point.step, point.value) for point in points)
    return RunRecord(
        run_id=run.info.run_id,
        experiment_id=run.info.experiment_id,
        name=run.info.run_name,
        status=run.info.status,
        tags={key: value for key, value in tags.items() if not key.startswith("mlflow.")},
        system_tags={key: value for key, value in tags.items() if key.startswith("mlflow.")},
        params=dict(run.data.params),
        metrics=dict(run.data.metrics),
        history=history,
        artifacts=tuple(sorted(_artifact_files(client, run.info.run_id, None))),
        artifact_uri=run.info.artifact_uri,
    )


def _step_order(metric: Any) -> tuple[int, int]:
    return metric.step, metric.timestamp


def _artifact_files(client: MlflowClient, run_id: str, path: str | None) -> list[str]:
    files = []
    for info in client.list_artifacts(run_id, path):
        files.extend(_artifact_files(client, run_id, info.path) if info.is_dir else [info.path])
    return files
