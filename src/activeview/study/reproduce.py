"""Run a reproduction preset as MLflow runs of one experiment, then read them back for tables.

Every planned run (:func:`activeview.study.presets.plan_runs`) that the experiment does not
already hold as FINISHED (matched by its method, category, seed and observation tags, the world
hash of its dataset and the hash of its configuration, never by the dataset's path) is run:
reference policies (Random, Expert, Oracle) in this process, logged like a fit (tags, params,
``evaluation/<split>.json``, ``<split>/*`` metrics for each protocol of the preset's
``evaluation``), and trained methods as ``activeview fit``
processes through the preset's launcher (:mod:`activeview.study.launchers`: local subprocesses
``workers`` at a time, or a SLURM job array via submitit). With the preset's
``offline_from_online``, an offline method's run is logged in this process from the offline
stage of its online counterpart's finished fit (tag ``derived_from``). An interrupted
reproduction therefore resumes where it stopped. The tables are built from
what MLflow holds afterwards, one set per protocol (``table1.md`` for the headline split,
``table1_train_heldout.md`` for the paper's), so a run that crashed is missing there, with its
reason. Every
run carries the tag ``study`` (``<preset>/<experiment>``), which the MLflow UI can group by.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass
from pathlib import Path

from mlflow.entities import Metric, Param

from activeview.data import load_bank
from activeview.data.storage import read_manifest
from activeview.envs.episodes import stored_split
from activeview.evaluation.evaluate import evaluate
from activeview.evaluation.report import EvaluationReport
from activeview.study.launchers import Launcher, Outcome, Store, make_launcher
from activeview.study.paper import METHOD_NAMES
from activeview.study.presets import (
    PlannedRun,
    Preset,
    ablation_observation,
    plan_runs,
    run_config_hash,
    run_name,
    start_order,
    table_observation,
)
from activeview.study.results import Reproduction, RunResult
from activeview.study.tables import write_tables
from activeview.tracking import (
    TrackingConfig,
    check_reachable,
    dataset_tags,
    ensure_experiment,
    find_runs,
    log_json,
    mark_stale_runs,
    open_client,
    process_tags,
    resolve_tracking_uri,
    run_tags,
)
from activeview.training.fit import OFFLINE_BEST_STAGE, metric_key
from activeview.utils.environment import environment_variable

RunKey = tuple[str, str, int, str]
PROGRESS_BAR = "MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR"


def open_store(preset: Preset) -> Store:
    """The preset's store, reachable, with its experiment created (fits then only join it)."""
    root = preset.tracking_root.resolve()
    config = TrackingConfig(root=str(root), experiment=preset.experiment)
    uri, artifact_location = resolve_tracking_uri(config)
    check_reachable(uri, config.timeout_s)
    client = open_client(uri)
    experiment_id = ensure_experiment(client, preset.experiment, artifact_location)
    mark_stale_runs(client, experiment_id)  # runs of killed fits, which are run again
    return Store(uri, preset.experiment, experiment_id, root, f"{preset.name}/{preset.experiment}")


def run_key(tags: Mapping[str, str]) -> RunKey | None:
    try:
        return (tags["method"], tags["category"], int(tags["seed"]), tags["observation"])
    except (KeyError, ValueError):
        return None


def finished_runs(
    store: Store, plan: Sequence[PlannedRun], world_hash: str, evaluation: object
) -> dict[RunKey, str]:
    """Run id of the latest FINISHED run of every planned key, on the same world and config."""
    expected = {run.key: reference_or_fit_hash(run, evaluation) for run in plan}
    done: dict[RunKey, str] = {}
    for record in find_runs(store.uri, store.experiment, finished_only=True):
        key = run_key(record.tags)
        if (
            key in expected
            and record.tags.get("world_hash") == world_hash
            and record.tags.get("run_config") == expected[key]
        ):
            done[key] = record.run_id  # oldest first: a later run replaces an earlier one
    return done


def reference_or_fit_hash(run: PlannedRun, evaluation: object) -> str:
    """A fit's arguments hold its evaluation; a reference run's evaluation is hashed beside;
    an offline stage's run hashes its source fit's."""
    if run.source is not None:
        return run_config_hash(run, reference_or_fit_hash(run.source, evaluation))
    if run.config is None:
        return run_config_hash(run, dataclasses.asdict(evaluation))
    return run_config_hash(run)


# --- Reference policies -------------------------------------------------------------------------


def run_reference(run: PlannedRun, preset: Preset, dataset: Path, store: Store) -> Outcome:
    """Evaluate a reference policy and log it as a finished MLflow run."""
    started = time.perf_counter()
    evaluation = preset.evaluation
    client = store.client
    tags = run_tags(run.method, [run.category], run.observation, run.seed) | {
        "study": store.study,
        "run_config": reference_or_fit_hash(run, evaluation),
        **dataset_tags(read_manifest(dataset)),
        **process_tags(),
    }
    created = client.create_run(store.experiment_id, tags=tags, run_name=run_name(run))
    run_id = created.info.run_id
    try:
        splits = sorted({stored_split(split) for split in evaluation.splits})
        bank = load_bank(dataset, [run.category], splits=splits, images=False)
        params = {
            "policy": run.method,
            "data.dataset": str(dataset),
            "data.categories": json.dumps([run.category]),
            "seed_everything": str(run.seed),
            "evaluation.split": evaluation.split,
            "evaluation.heldout": str(evaluation.heldout).lower(),
            "evaluation.episodes": str(evaluation.episodes),
            "evaluation.seed": str(evaluation.seed + run.seed),
        }
        client.log_batch(run_id, params=[Param(k, v) for k, v in params.items()])
        for split in evaluation.splits:
            # The default held-out fraction, as the fits hold out unless overridden.
            report = evaluate(
                bank, run.method, split, evaluation.episodes, evaluation.seed + run.seed
            )
            key = metric_key(split)
            log_json((client, run_id), report.to_json(), f"evaluation/{key}.json")
            now = int(time.time() * 1000)
            metrics = report.metrics(key).items()
            client.log_batch(run_id, metrics=[Metric(k, v, now, 0) for k, v in metrics])
    except Exception as error:
        client.set_terminated(run_id, "FAILED")
        return Outcome(run, "failed", time.perf_counter() - started, f"{error}")
    client.set_terminated(run_id, "FINISHED")
    return Outcome(run, "finished", time.perf_counter() - started)


# --- Offline stages of online fits ---------------------------------------------------------------


def run_offline_stage(
    run: PlannedRun, source_id: str | None, preset: Preset, dataset: Path, store: Store
) -> Outcome:
    """Log an offline method's run from its source, the finished online fit ``source_id`` of
    the same category and seed (None: it did not finish), whose first epochs are this method's
    fit. Its evaluations of the offline stage's best checkpoint (``<split>_offline_best``)
    become this run's ``<split>``."""
    assert run.source is not None
    if source_id is None:
        return Outcome(run, "failed", 0.0, f"its online fit {run.source.label} did not finish")
    started = time.perf_counter()
    reports = {}
    with tempfile.TemporaryDirectory() as scratch:
        for split in preset.evaluation.splits:
            artifact = f"evaluation/{metric_key(split, OFFLINE_BEST_STAGE)}.json"
            report, reason = _download_report(store, source_id, artifact, Path(scratch) / split)
            if report is None:
                return Outcome(run, "failed", time.perf_counter() - started, reason)
            reports[split] = report.renamed(run.method)
    client = store.client
    tags = run_tags(run.method, [run.category], run.observation, run.seed) | {
        "study": store.study,
        "run_config": reference_or_fit_hash(run, preset.evaluation),
        "derived_from": source_id,
        **dataset_tags(read_manifest(dataset)),
        **process_tags(),
    }
    run_id = client.create_run(store.experiment_id, tags=tags, run_name=run_name(run)).info.run_id
    params = {"policy": run.method, "derived_from": source_id, "stage": OFFLINE_BEST_STAGE}
    client.log_batch(run_id, params=[Param(k, v) for k, v in params.items()])
    now = int(time.time() * 1000)
    for split, report in reports.items():
        key = metric_key(split)
        log_json((client, run_id), report.to_json(), f"evaluation/{key}.json")
        metrics = report.metrics(key).items()
        client.log_batch(run_id, metrics=[Metric(k, v, now, 0) for k, v in metrics])
    client.set_terminated(run_id, "FINISHED")
    return Outcome(run, "finished", time.perf_counter() - started)


# --- The whole reproduction ---------------------------------------------------------------------


def execute(
    runs: Sequence[PlannedRun],
    preset: Preset,
    dataset: Path,
    store: Store,
    logs: Path,
    launcher: Launcher,
    report: Callable[[str], None] = print,
) -> list[Outcome]:
    """Run every planned run: reference policies first, then the fits through ``launcher`` in
    :func:`start_order`, then the offline stages of finished fits."""
    logs.mkdir(parents=True, exist_ok=True)
    outcomes = []
    total = len(runs)
    started = time.perf_counter()

    def done(outcome: Outcome) -> Outcome:
        outcomes.append(outcome)
        elapsed = time.perf_counter() - started
        line = f"[{len(outcomes)}/{total} {elapsed:.0f}s] {outcome.status} {outcome.run.label}"
        report(f"{line} ({outcome.seconds:.0f}s){': ' + outcome.reason if outcome.reason else ''}")
        return outcome

    for run in runs:
        if run.is_reference:
            done(run_reference(run, preset, dataset, store))
    fits = [run for run in runs if run.config is not None]
    for outcome in launcher.launch(start_order(fits, preset.start_first), store, logs):
        done(outcome)
    stages = [run for run in runs if run.source is not None]
    if stages:
        world_hash = read_manifest(dataset)["world_hash"]
        sources = [run.source for run in stages]
        finished = finished_runs(store, sources, world_hash, preset.evaluation)
        for run in stages:
            done(run_offline_stage(run, finished.get(run.source.key), preset, dataset, store))
    return outcomes


def read_results(
    preset: Preset,
    plan: Sequence[PlannedRun],
    store: Store,
    dataset: Path,
    failures: Mapping[RunKey, str],
    split: str | None = None,
) -> Reproduction:
    """The tables' input, read back from MLflow: every planned run's evaluation report on
    ``split`` (default: the preset's headline split)."""
    split = preset.evaluation.split if split is None else split
    done = finished_runs(store, plan, read_manifest(dataset)["world_hash"], preset.evaluation)
    artifact = f"evaluation/{metric_key(split)}.json"
    results = []
    with tempfile.TemporaryDirectory() as scratch:
        for index, run in enumerate(plan):
            report, reason = None, failures.get(run.key, "no finished run in MLflow")
            if run.key in done:
                report, reason = _download_report(
                    store, done[run.key], artifact, Path(scratch) / str(index)
                )
            results.append(
                RunResult(run.method, run.category, run.seed, run.observation, report, reason)
            )
    return Reproduction(
        results=tuple(results),
        methods=tuple(sorted(preset.methods, key=list(METHOD_NAMES).index)),
        categories=preset.categories,
        seeds=preset.seeds,
        observations={m: table_observation(preset, m) for m in preset.methods},
        ablation_method=preset.ablation_method,
        ablation={v: ablation_observation(preset, v) for v in preset.ablation},
        protocol=split,
    )


def _download_report(
    store: Store, run_id: str, artifact: str, scratch: Path
) -> tuple[EvaluationReport | None, str]:
    scratch.mkdir(parents=True)
    try:
        with quiet_downloads():
            path = store.client.download_artifacts(run_id, artifact, str(scratch))
    except Exception as error:  # MLflow raises several kinds for a missing artifact
        return None, f"run {run_id} has no {artifact} ({type(error).__name__})"
    return EvaluationReport.from_json(json.loads(Path(path).read_text())), ""


def quiet_downloads() -> AbstractContextManager[None]:
    """No MLflow progress bar per downloaded report (one line each, dozens of them)."""
    return environment_variable(PROGRESS_BAR, "false")


def write_run_list(
    path: Path, plan: Sequence[PlannedRun], reproduction: Reproduction, outcomes: Sequence[Outcome]
) -> Path:
    """``runs.csv``: every planned run, whether the tables have it, and this invocation's work."""
    by_key = {o.run.key: o for o in outcomes}
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(
            [
                "method",
                "category",
                "seed",
                "observation",
                "in_tables",
                "this_run",
                "seconds",
                "reason",
                "log",
            ]
        )
        for run, result in zip(plan, reproduction.results, strict=True):
            outcome = by_key.get(run.key)
            writer.writerow(
                [
                    run.method,
                    run.category,
                    run.seed,
                    run.observation,
                    result.report is not None,
                    outcome.status if outcome else "skipped (finished before)",
                    f"{outcome.seconds:.1f}" if outcome else "",
                    result.reason if result.report is None else "",
                    outcome.log if outcome and outcome.log else "",
                ]
            )
    return path


@dataclass(frozen=True)
class Summary:
    planned: int
    skipped: int
    outcomes: tuple[Outcome, ...]
    reproduction: Reproduction
    written: tuple[Path, ...]

    @property
    def missing(self) -> list[RunResult]:
        return self.reproduction.missing


def reproduce(
    preset: Preset,
    out: Path,
    dry_run: bool = False,
    report: Callable[[str], None] = print,
) -> Summary | None:
    """Run what the experiment lacks, then write the tables under ``out`` (None: dry run)."""
    dataset = preset.dataset.resolve()
    store = open_store(preset)
    launcher = make_launcher(
        preset.launcher, preset.workers, preset.gpus, preset.slurm, store, out.resolve()
    )
    plan = plan_runs(preset, dataset)
    done = finished_runs(store, plan, read_manifest(dataset)["world_hash"], preset.evaluation)
    todo = [run for run in plan if run.key not in done]
    report(
        f"{preset.name}: {len(plan)} runs planned in experiment {preset.experiment!r} "
        f"({store.uri}), {len(plan) - len(todo)} finished before, {len(todo)} to run "
        f"with {launcher.describe()}"
    )
    if dry_run:
        for run in todo:
            report(f"  would run {run.label}")
        return None
    out.mkdir(parents=True, exist_ok=True)
    outcomes = execute(todo, preset, dataset, store, (out / "logs").resolve(), launcher, report)
    failures = {o.run.key: o.reason for o in outcomes if o.status == "failed"}
    reproduction, *others = [
        read_results(preset, plan, store, dataset, failures, split)
        for split in preset.evaluation.splits
    ]
    written = write_tables(reproduction, out, preset.bootstrap)
    for other in others:
        written += write_tables(other, out, preset.bootstrap)
    written.append(write_run_list(out / "runs.csv", plan, reproduction, outcomes))
    return Summary(len(plan), len(plan) - len(todo), tuple(outcomes), reproduction, tuple(written))
