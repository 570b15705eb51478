"""Lever ablations: named training recipes x seeds, each against the Expert on the same episodes.

An ablation file (``configs/ablation/*.yaml``) names a dataset, seeds and one row per lever: an
experiment config plus overrides. Every (row, seed) is one ``activeview fit`` in one MLflow
experiment, named after the lever and seed. A run already FINISHED with the same configuration
(its ``run_config`` tag, a hash of the config file and the arguments) is not run again, so an
interrupted ablation resumes. The table is built from the runs' evaluation reports: one row
per lever with the mean reward over seeds, its ratio to the Expert's on the very episodes the
fits were evaluated on (a hierarchical bootstrap over seeds and episodes), per category, and
the failure rate beside the Expert's. A row that names a ``baseline`` (another row) also gets
its difference in mean reward from it, with a paired interval: both rows' fits are evaluated on
the same episodes, so the episodes are resampled together (:func:`paired_difference`) and
their own difficulty drops out of the comparison. Each evaluation the fits logged gets its own
table: the headline split (``ablation.md``), the paper's protocol
(``ablation_train_heldout.md``) and the offline stage (``ablation_test_offline.md``, DT-Offline
of an online recipe). Where the fits logged their RTG curves (return-conditioned policies),
``rtg_curve.md`` / ``.csv`` / ``.png`` give each row's validation reward per target return over
seeds, and ``diagnostics.md`` the range over seeds of each run diagnostic (``DIAGNOSTICS``) at
the fits' last validation. Where rows name baselines and the fits evaluated their offline
stage, ``ordering.md`` gives the paper's ordering step by step (:func:`ordering_table`).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from activeview.data import load_bank
from activeview.data.storage import read_manifest
from activeview.envs.episodes import DEFAULT_HELDOUT_FRACTION, stored_split
from activeview.evaluation.evaluate import evaluate
from activeview.evaluation.figures import plot_rtg_curves
from activeview.evaluation.report import EvaluationReport
from activeview.evaluation.statistics import Interval, paired_difference, ratio_to_reference
from activeview.study.launchers import LocalLauncher, Outcome, Store
from activeview.study.presets import PlannedRun, fit_args, run_config_hash
from activeview.study.reproduce import PROGRESS_BAR
from activeview.study.results import BootstrapConfig, SeedSummary, Table
from activeview.tracking import (
    TrackingConfig,
    check_reachable,
    ensure_experiment,
    find_runs,
    mark_stale_runs,
    open_client,
    resolve_tracking_uri,
)
from activeview.training.checkpoints import generator_version
from activeview.utils.config import from_mapping, load_yaml
from activeview.utils.environment import environment_variable
from activeview.utils.errors import ConfigError
from activeview.world.config import WorldConfig

Reports = Mapping[str, Mapping[str, Sequence[EvaluationReport]]]  # by artefact stem, by row


@dataclass(frozen=True)
class LeverFile:
    """One row: ``config`` (an experiment YAML) with ``overrides`` ``{fit key: value}``;
    ``baseline`` names another row to compare it with on the same episodes."""

    config: str
    overrides: dict[str, Any] = field(default_factory=dict)
    note: str = ""
    baseline: str = ""


@dataclass(frozen=True)
class ComparisonFile:
    """A row of another ablation file (e.g. the same recipe on another world) to compare a row
    of this one with, on the episodes both were evaluated on."""

    ablation: str
    row: str


@dataclass(frozen=True)
class AblationFile:
    """An ablation YAML as written.

    Args:
        dataset: the interactive dataset every fit trains and is evaluated on.
        experiment: the MLflow experiment of the fits.
        tracking_root: the local MLflow store (and checkpoints) folder.
        workers: fits run at once (each with cores / workers torch threads).
        seeds: training seeds, one fit per lever each.
        levers: row name -> :class:`LeverFile`, in table order.
        bootstrap: the intervals of the ratios to the Expert.
        compare: row name -> :class:`ComparisonFile`, each pair's difference in mean reward
            paired on their shared episodes (``comparison.md``).
    """

    dataset: str
    experiment: str
    levers: dict[str, LeverFile]
    tracking_root: str = "mlruns"
    workers: int = 1
    seeds: tuple[int, ...] = (0, 1, 2)
    bootstrap: BootstrapConfig = BootstrapConfig()
    compare: dict[str, ComparisonFile] = field(default_factory=dict)


def load_ablation(
    path: str | Path, dataset: Path | None = None, comparisons: bool = True
) -> AblationFile:
    """Read and check an ablation file; ``dataset`` replaces the file's. ``comparisons=False``
    drops its ``compare`` entries (a compared file's own are not followed)."""
    raw = load_yaml(path)
    if dataset is not None:
        raw["dataset"] = str(dataset)
    if not comparisons:
        raw.pop("compare", None)
    spec = from_mapping(AblationFile, raw, f"ablation {path}: ")
    if not spec.levers:
        raise ConfigError(f"ablation {path}: levers is empty: name at least one row")
    if spec.workers < 1 or not spec.seeds:
        raise ConfigError(f"ablation {path}: workers must be >= 1 and seeds not empty")
    for name, lever in spec.levers.items():
        if not Path(lever.config).is_file():
            raise ConfigError(
                f"ablation {path}: levers.{name}.config {lever.config} does not exist"
            )
        if lever.baseline and (lever.baseline == name or lever.baseline not in spec.levers):
            others = sorted(set(spec.levers) - {name})
            raise ConfigError(
                f"ablation {path}: levers.{name}.baseline {lever.baseline!r} is not another row "
                f"of this file: name one of {others}"
            )
        fixed = {"seed_everything", "data.dataset", "tracking", "evaluation"} & set(lever.overrides)
        if fixed:
            raise ConfigError(
                f"ablation {path}: levers.{name}.overrides sets {sorted(fixed)}, which the "
                "ablation fixes for every row (dataset, seed, tracking, evaluation)"
            )
    for name, other in spec.compare.items():
        where = f"ablation {path}: compare.{name}"
        if name not in spec.levers:
            raise ConfigError(
                f"{where}: {name!r} is not a row of this file: name one of {sorted(spec.levers)}"
            )
        if not Path(other.ablation).is_file():
            raise ConfigError(f"{where}.ablation {other.ablation} does not exist")
        rows = load_ablation(other.ablation, comparisons=False).levers
        if other.row not in rows:
            raise ConfigError(
                f"{where}.row {other.row!r} is not a row of {other.ablation}: name one of "
                f"{sorted(rows)}"
            )
    return spec


def plan_fits(spec: AblationFile) -> list[PlannedRun]:
    """One fit per (lever, seed), rows first; ``method`` carries the lever's name."""
    return [
        PlannedRun(
            method=name,
            category="all",
            seed=seed,
            observation="as-configured",
            config=Path(lever.config),
            args=(
                *fit_args(lever.overrides),
                *("--seed_everything", str(seed)),
                *("--data.dataset", spec.dataset),
                *("--trainer.enable_progress_bar", "false"),
            ),
        )
        for name, lever in spec.levers.items()
        for seed in spec.seeds
    ]


def open_ablation_store(spec: AblationFile) -> Store:
    root = Path(spec.tracking_root).resolve()
    config = TrackingConfig(root=str(root), experiment=spec.experiment)
    uri, artifact_location = resolve_tracking_uri(config)
    check_reachable(uri, config.timeout_s)
    client = open_client(uri)
    experiment_id = ensure_experiment(client, spec.experiment, artifact_location)
    mark_stale_runs(client, experiment_id)
    return Store(uri, spec.experiment, experiment_id, root, f"ablation/{spec.experiment}")


def finished_fits(store: Store, plan: Sequence[PlannedRun], world_hash: str) -> dict[str, str]:
    """Run id of the latest FINISHED run per planned fit, matched by its configuration hash and
    its world (the hash leaves the dataset's path out, so another world's fits would match)."""
    wanted = {run_config_hash(run): run.label for run in plan}
    done: dict[str, str] = {}
    for record in find_runs(store.uri, store.experiment, finished_only=True):
        label = wanted.get(record.tags.get("run_config", ""))
        if label is not None and record.tags.get("world_hash") == world_hash:
            done[label] = record.run_id
    return done


def dataset_world_hash(spec: AblationFile) -> str:
    """The world hash of the ablation's dataset (refused by name if it is missing)."""
    return read_manifest(Path(spec.dataset))["world_hash"]


def run_ablation(
    spec: AblationFile, out: Path, report: Callable[[str], None] = print
) -> list[Outcome]:
    """Run the fits the store does not hold yet, ``spec.workers`` at a time."""
    store = open_ablation_store(spec)
    plan = plan_fits(spec)
    done = finished_fits(store, plan, dataset_world_hash(spec))
    todo = [run for run in plan if run.label not in done]
    report(f"{len(plan) - len(todo)} of {len(plan)} fits finished already; running {len(todo)}")
    logs = (out / "logs").resolve()
    logs.mkdir(parents=True, exist_ok=True)
    outcomes = []
    for outcome in LocalLauncher(spec.workers).launch(todo, store, logs):
        report(f"{outcome.run.label}: {outcome.status} ({outcome.seconds:.0f}s) {outcome.reason}")
        outcomes.append(outcome)
    return outcomes


def finished_runs(spec: AblationFile) -> tuple[Store, list[tuple[str, str]]]:
    """The store and (lever, run id) of each planned fit that finished, in plan order."""
    store = open_ablation_store(spec)
    plan = plan_fits(spec)
    done = finished_fits(store, plan, dataset_world_hash(spec))
    return store, [(run.method, done[run.label]) for run in plan if run.label in done]


def headline_stem(store: Store, run_id: str) -> str:
    """The artefact stem of a fit's headline evaluation (``test`` unless it set another split)."""
    split = store.client.get_run(run_id).data.params.get("evaluation.split", "test")
    return split.replace("-", "_")


def evaluation_stems(store: Store, run_id: str) -> list[str]:
    """The evaluations a fit logged (``evaluation/<stem>.json``), its headline first: the
    paper's protocol ``train_heldout`` and the offline stage ``<split>_offline`` besides."""
    names = [Path(item.path).name for item in store.client.list_artifacts(run_id, "evaluation")]
    stems = sorted(name.removesuffix(".json") for name in names if name.endswith(".json"))
    headline = headline_stem(store, run_id)
    return [headline, *(stem for stem in stems if stem != headline)]


def read_reports(spec: AblationFile) -> dict[str, dict[str, list[EvaluationReport]]]:
    """Every evaluation the finished fits logged, by artefact stem (the first fit's headline
    first), then by lever: one report per finished seed that logged it. One pass over the
    store: each run's artefact list is read once."""
    store, runs = finished_runs(spec)
    by_stem: dict[str, dict[str, list[EvaluationReport]]] = {}
    with environment_variable(PROGRESS_BAR, "false"):
        for lever, run_id in runs:
            for stem in evaluation_stems(store, run_id):
                path = store.client.download_artifacts(run_id, f"evaluation/{stem}.json")
                report = EvaluationReport.from_json(json.loads(Path(path).read_text()))
                by_stem.setdefault(stem, {name: [] for name in spec.levers})[lever].append(report)
    return by_stem


RTG_METRIC = "rtg/val_reward_"
RTG_DROPS = "rtg/drops"
# The run diagnostics of every DT fit (*Tracking*) that ``diagnostics.md`` gives per lever.
DIAGNOSTICS = (
    "train_plans/x_expert",
    "val/x_expert",
    "generalisation_gap",
    "val/oracle_agreement",
    "val/regret",
)


def read_run_metrics(spec: AblationFile) -> dict[str, list[dict[str, float]]]:
    """Each lever's finished fits' metrics, one ``{key: last logged value}`` per seed."""
    store, runs = finished_runs(spec)
    metrics: dict[str, list[dict[str, float]]] = {name: [] for name in spec.levers}
    for lever, run_id in runs:
        metrics[lever].append(store.client.get_run(run_id).data.metrics)
    return metrics


def rtg_curve(run: Mapping[str, float]) -> dict[float, float]:
    """One fit's RTG curve ``{target: validation reward}``, empty if it logged none."""
    return {
        float(key.removeprefix(RTG_METRIC)): value
        for key, value in run.items()
        if key.startswith(RTG_METRIC)
    }


def rtg_curves(
    metrics: Mapping[str, Sequence[Mapping[str, float]]],
) -> dict[str, list[dict[float, float]]]:
    """Each lever's RTG curves, one per seed that logged one (the DT's fits log theirs at the
    end of training); levers with none are left out."""
    curves = {name: [c for c in map(rtg_curve, runs) if c] for name, runs in metrics.items()}
    return {name: runs for name, runs in curves.items() if runs}


def diagnostics_table(
    spec: AblationFile, metrics: Mapping[str, Sequence[Mapping[str, float]]]
) -> Table:
    """One row per lever that logged diagnostics: the range over seeds of each one's value
    at the fit's last validation."""
    rows, records = [], []
    for name, runs in metrics.items():
        values = {key: [run[key] for run in runs if key in run] for key in DIAGNOSTICS}
        if not any(values.values()):
            continue
        cells = [f"{min(v):.2f} to {max(v):.2f}" if v else "-" for v in values.values()]
        rows.append((name, f"{len(runs)}/{len(spec.seeds)}", *cells))
        means = {key: float(np.mean(v)) if v else None for key, v in values.items()}
        records.append({"lever": name, "seeds": len(runs)} | means)
    notes = (
        "Each cell: the lowest to the highest value over seeds at the fit's last validation "
        "(its last logged value; *Tracking* in the README defines the diagnostics).",
    )
    return Table(
        "diagnostics",
        f"Run diagnostics ({spec.experiment})",
        ("lever", "seeds", *(f"`{key}`" for key in DIAGNOSTICS)),
        tuple(rows),
        tuple(records),
        notes,
    )


def curve_targets(curves: Mapping[str, Sequence[dict[float, float]]]) -> list[float]:
    return sorted({target for runs in curves.values() for curve in runs for target in curve})


def curve_matrix(
    name: str, runs: Sequence[dict[float, float]], targets: Sequence[float]
) -> np.ndarray:
    """(seeds, targets) rewards of one lever's curves, which must share their targets."""
    if any(sorted(curve) != list(targets) for curve in runs):
        raise ConfigError(
            f"{name}: its fits logged RTG curves over other targets than the ablation's other "
            f"fits ({list(targets)}): give every fit the same diagnostics.rtg_targets"
        )
    return np.array([[curve[t] for t in targets] for curve in runs], dtype=np.float64)


def rtg_table(
    spec: AblationFile,
    targets: Sequence[float],
    curves: Mapping[str, np.ndarray],
    drops: Mapping[str, Sequence[float]] | None = None,
) -> Table:
    """One row per lever from its (seeds, targets) curves: the validation reward at each
    target over seeds, its rank correlation with the target, how many seeds rise strictly
    from each target to the next, and, from each fit's ``rtg/drops`` (``drops``, per lever:
    the seeds that logged it), how many seeds have a step whose paired interval lies below 0."""
    drops = drops or {}
    rows, records = [], []
    for name, rewards in curves.items():
        dropped = [count > 0 for count in drops.get(name, ())]
        seeds = len(rewards)
        spearman = SeedSummary(
            tuple(float(stats.spearmanr(targets, row).statistic) for row in rewards),
            len(spec.seeds),
        )
        rising = int((np.diff(rewards, axis=1) > 0).all(axis=1).sum())
        cells = [SeedSummary(tuple(column), len(spec.seeds)) for column in rewards.T]
        rows.append(
            (
                name,
                f"{seeds}/{len(spec.seeds)}",
                *(cell.format() for cell in cells),
                spearman.format(),
                f"{rising}/{seeds}",
                f"{sum(dropped)}/{len(dropped)}" if dropped else "-",
            )
        )
        records.append(
            {
                "lever": name,
                "seeds": seeds,
                **{f"val_reward_{t:g}": c.mean for t, c in zip(targets, cells, strict=True)},
                "spearman": spearman.mean,
                "rising_seeds": rising,
                "dropping_seeds": sum(dropped) if dropped else None,
            }
        )
    header = (
        "lever",
        "seeds",
        *(f"R = {t:g}" for t in targets),
        "Spearman",
        "seeds rising at every step",
        "seeds with a step down beyond noise",
    )
    notes = (
        "Validation reward (mean ± sd over seeds) of the greedy policy after training, rolled "
        "out from each target return (its first return-to-go) on the validation plans "
        "(`rtg/val_reward_<R>` of each fit).",
        "A step down beyond noise: a target whose reward minus the target below's, paired on "
        "the same episodes, has its 95 % bootstrap interval below 0 (`rtg/drops` of each fit; "
        "'-' for fits logged before it was).",
    )
    return Table(
        "rtg_curve",
        f"RTG curves ({spec.experiment})",
        header,
        tuple(rows),
        tuple(records),
        notes,
    )


def expert_report(spec: AblationFile, like: EvaluationReport) -> EvaluationReport:
    """The Expert on the episodes ``like`` was evaluated on (same split, count and seed)."""
    bank = load_bank(
        spec.dataset, list(like.categories), splits=[stored_split(like.split)], images=False
    )
    episodes = like.overall.episodes
    fraction = like.heldout_fraction
    return evaluate(
        bank,
        "expert",
        like.split,
        episodes,
        like.seed or 0,
        like.horizon,
        DEFAULT_HELDOUT_FRACTION if fraction is None else fraction,
    )


def episode_matrix(
    reports: Sequence[EvaluationReport], category: str | None, lever: str = "the Expert"
) -> np.ndarray:
    """(runs, episodes) rewards of one category (None: every episode), for the bootstrap."""
    rows = [
        np.concatenate(
            [
                np.asarray(metrics.episode_rewards, dtype=np.float64)
                for name, metrics in report.categories.items()
                if category is None or name == category
            ]
        )
        for report in reports
    ]
    if len({row.shape for row in rows}) > 1:
        raise ConfigError(
            f"{lever}: its runs were evaluated on other episodes than each other (episode "
            f"counts {sorted({row.size for row in rows})}): evaluate every fit on the same ones"
        )
    return np.stack(rows)


def paired_reward_difference(
    spec: AblationFile,
    first: tuple[str, Sequence[EvaluationReport]],
    second: tuple[str, Sequence[EvaluationReport]],
) -> Interval | None:
    """Mean reward of the ``first`` (label, runs) minus the ``second``'s over the same episodes,
    paired; None before either has a finished fit."""
    (name, runs), (other, reference) = first, second
    if not runs or not reference:
        return None
    if {r.episode_key() for r in (*runs, *reference)} != {runs[0].episode_key()}:
        raise ConfigError(
            f"{name}: its runs and {other}'s were evaluated on other episodes than each other: "
            "evaluate every fit on the same ones"
        )
    boot = spec.bootstrap
    return paired_difference(
        episode_matrix(runs, None, name),
        episode_matrix(reference, None, other),
        "mean",
        boot.reps,
        boot.confidence,
        boot.seed,
    )


def baseline_difference(
    spec: AblationFile,
    name: str,
    reports: Mapping[str, Sequence[EvaluationReport]],
) -> Interval | None:
    """Row ``name``'s mean reward minus its baseline row's over the same episodes, paired; None
    without a baseline or before either row has a finished fit."""
    baseline = spec.levers[name].baseline
    if not baseline:
        return None
    return paired_reward_difference(
        spec, (name, reports[name]), (f"its baseline {baseline}", reports.get(baseline, []))
    )


def ablation_table(
    spec: AblationFile,
    reports: Mapping[str, Sequence[EvaluationReport]],
    expert: EvaluationReport,
    stem: str = "",
) -> Table:
    """One row per lever: reward over seeds, x Expert with its interval, per category, failures.
    A ``stem`` other than the headline's names the table ``ablation_<stem>``."""
    categories = tuple(expert.categories)
    boot = spec.bootstrap
    paired = any(lever.baseline for lever in spec.levers.values())
    rows, records = [], []
    for name, runs in reports.items():
        if not runs:
            empty = 5 + len(categories) + paired
            rows.append((name, f"0/{len(spec.seeds)}", *("-",) * empty))
            continue
        difference = baseline_difference(spec, name, reports)
        reward = SeedSummary(tuple(r.overall.reward_mean for r in runs), len(spec.seeds))
        failure = SeedSummary(tuple(r.overall.failure_rate for r in runs), len(spec.seeds))
        ratios = expert_ratios(spec, name, runs, expert)
        ratio, per_category = ratios[None], [ratios[c] for c in categories]
        paired_ratios = {}
        if {r.episode_key() for r in runs} == {expert.episode_key()}:
            paired_ratios = expert_ratios(spec, name, runs, expert, paired=True)
        rows.append(
            (
                name,
                f"{len(runs)}/{len(spec.seeds)}",
                reward.format(),
                ratio.text(),
                paired_ratios[None].text() if paired_ratios else "n/a",
                *(r.text() for r in per_category),
                failure.format(digits=3),
                f"{failure.mean / max(expert.overall.failure_rate, 1e-9):.2f}",
                *((format_difference(difference, spec.levers[name].baseline),) if paired else ()),
            )
        )
        records.append(
            {
                "lever": name,
                "seeds": len(runs),
                "reward_mean": reward.mean,
                "reward_std_over_seeds": reward.std,
                "x_expert": ratio.point,
                "x_expert_low": ratio.low,
                "x_expert_high": ratio.high,
                **paired_ratio_record(paired_ratios),
                **{f"x_expert_{c}": r.point for c, r in zip(categories, per_category, strict=True)},
                "failure_rate": failure.mean,
                "failure_x_expert": failure.mean / max(expert.overall.failure_rate, 1e-9),
                **(difference_record(difference, spec.levers[name].baseline) if paired else {}),
            }
        )
    header = (
        "lever",
        "seeds",
        "reward (mean ± sd over seeds)",
        "x Expert [95 % CI]",
        "x Expert [95 % CI, paired]",
        *(f"{c} x Expert" for c in categories),
        "failure rate",
        "failure x Expert",
        *(("reward - baseline row [95 % CI, paired]",) if paired else ()),
    )
    notes = (
        f"Expert on the same {expert.overall.episodes} {expert.split} episodes: reward "
        f"{expert.overall.reward_mean:.2f}, failure rate {expert.overall.failure_rate:.3f}.",
        f"Intervals: {boot.confidence:.0%} hierarchical bootstrap over seeds and episodes "
        f"({boot.reps} resamples), the Expert resampled independently.",
        "x Expert [95 % CI, paired]: the same ratio, its interval drawing the row's seeds on "
        "their own and the episodes together with the Expert's (a paired, crossed bootstrap), "
        "so an episode's difficulty, shared by both, leaves the interval; per category in the "
        "CSV (x_expert_<category>_paired_low / _high); n/a where the row's episodes are not "
        "the Expert's.",
        *(
            (
                "reward - baseline row: the difference in mean reward from the row it names, "
                "on the same episodes; its interval resamples each row's seeds on their own and "
                "the episodes together (a paired, crossed bootstrap).",
            )
            if paired
            else ()
        ),
        *(f"{name}: {lever.note}" for name, lever in spec.levers.items() if lever.note),
    )
    return Table(
        f"ablation_{stem}" if stem else "ablation",
        f"Lever ablation ({spec.experiment}{', ' + stem if stem else ''})",
        header,
        tuple(rows),
        tuple(records),
        notes,
    )


def expert_ratios(
    spec: AblationFile,
    name: str,
    runs: Sequence[EvaluationReport],
    expert: EvaluationReport,
    paired: bool = False,
) -> dict[str | None, Interval]:
    """Row ``name``'s x Expert overall (key None) and per category; ``paired`` draws the
    Expert's episodes together with the row's (they must be the same episodes)."""
    boot = spec.bootstrap
    return {
        category: ratio_to_reference(
            episode_matrix(runs, category, name),
            episode_matrix([expert], category),
            "mean",
            boot.reps,
            boot.confidence,
            boot.seed,
            paired=paired,
        )
        for category in (None, *expert.categories)
    }


def paired_ratio_record(ratios: Mapping[str | None, Interval]) -> dict[str, float]:
    record = {}
    for category, ratio in ratios.items():
        stem = "x_expert" if category is None else f"x_expert_{category}"
        record |= {f"{stem}_paired_low": ratio.low, f"{stem}_paired_high": ratio.high}
    return record


def format_difference(difference: Interval | None, baseline: str) -> str:
    if difference is None:
        return "-"
    return f"{format_interval(difference)} vs {baseline}"


def difference_record(difference: Interval | None, baseline: str) -> dict[str, Any]:
    if difference is None:
        return {"baseline": baseline or None}
    return {"baseline": baseline, **interval_record("reward_minus_baseline", difference)}


# The ordering table's steps: (column header, CSV record key).
ORDERING_STEPS = (
    ("baseline - its offline stage", "baseline_minus_offline"),
    ("its offline stage - row", "offline_minus_row"),
    ("baseline - row", "baseline_minus_row"),
)


def ordering_table(spec: AblationFile, by_stem: Reports) -> Table:
    """The paper's ordering DT-Online-Expert > DT-Offline > DT-Online-Random, step by step, for
    each row that names a baseline: the baseline row (DT-Online-Expert), the baseline's offline
    stage (DT-Offline) and the row (DT-Online-Random), their differences in mean reward paired
    on the same episodes, per protocol whose offline stage was evaluated."""
    rows, records = [], []
    for stem, reports in by_stem.items():
        offline = by_stem.get(f"{stem}_offline")
        if offline is None:
            continue
        for name, lever in spec.levers.items():
            if not lever.baseline:
                continue
            baseline = (lever.baseline, reports[lever.baseline])
            stage = (f"{lever.baseline}'s offline stage", offline[lever.baseline])
            row = (name, reports[name])
            steps = [
                paired_reward_difference(spec, first, second)
                for first, second in ((baseline, stage), (stage, row), (baseline, row))
            ]
            rows.append((stem, name, lever.baseline, *(format_interval(step) for step in steps)))
            record = {"protocol": stem, "row": name, "baseline": lever.baseline}
            for (_, key), step in zip(ORDERING_STEPS, steps, strict=True):
                record.update(interval_record(key, step))
            records.append(record)
    notes = (
        "Differences in mean reward over seeds and the same episodes, each interval a paired, "
        f"crossed bootstrap ({spec.bootstrap.confidence:.0%}, {spec.bootstrap.reps} resamples); "
        "the paper's ordering holds where the first two intervals lie above 0. The offline "
        "stage is the baseline fits' own, evaluated as DT-Offline.",
    )
    return Table(
        "ordering",
        f"The paper's ordering, paired ({spec.experiment})",
        ("protocol", "row", "baseline", *(header for header, _ in ORDERING_STEPS)),
        tuple(rows),
        tuple(records),
        notes,
    )


def split_plans(dataset: str, split: str) -> tuple[str, str] | None:
    """What fixes ``dataset``'s floor plans of ``split`` (a stored split): its world's split
    hash and its detector's checksum; None where it was built by another generator version,
    whose plans this code cannot vouch for."""
    manifest = read_manifest(Path(dataset))
    if generator_version(manifest) is None:
        return None
    config = from_mapping(WorldConfig, dict(manifest["world"]), "world")
    return config.split_hash(split), manifest["detector_checksum"]


def compared_reports(spec: AblationFile) -> dict[str, tuple[AblationFile, Reports]]:
    """Each ``compare`` entry's ablation file and its fits' reports, by this file's row."""
    files = {other.ablation for other in spec.compare.values()}
    loaded = {}
    for path in sorted(files):
        theirs = load_ablation(path, comparisons=False)
        loaded[path] = (theirs, read_reports(theirs))
    return {name: loaded[other.ablation] for name, other in spec.compare.items()}


def comparison_table(
    spec: AblationFile, by_stem: Reports, others: Mapping[str, tuple[AblationFile, Reports]]
) -> Table:
    """Each ``compare`` pair's difference in mean reward (this file's row minus the other
    file's), paired on the same episodes, per evaluation both logged; ``others`` is
    :func:`compared_reports`. Their datasets may be other worlds: a protocol is compared only
    where both hold the same plans of its split (the unseen test plans of two worlds that
    differ in training plans, say), else n/a."""
    rows, records = [], []
    plans: dict[tuple[str, str], tuple[str, str] | None] = {}  # each manifest read once

    def plans_of(dataset: str, split: str) -> tuple[str, str] | None:
        if (dataset, split) not in plans:
            plans[dataset, split] = split_plans(dataset, split)
        return plans[dataset, split]

    for name, other in spec.compare.items():
        theirs, their_stems = others[name]
        label = f"{other.row} ({other.ablation})"
        for stem, reports in by_stem.items():
            mine, reference = reports.get(name, []), their_stems.get(stem, {}).get(other.row, [])
            if not mine or not reference:
                continue
            split = stored_split(mine[0].split)
            same = plans_of(spec.dataset, split)
            if same is None or same != plans_of(theirs.dataset, split):
                rows.append((stem, name, label, f"n/a: other {split} plans"))
                records.append({"protocol": stem, "row": name, "other": label})
                continue
            difference = paired_reward_difference(spec, (name, mine), (label, reference))
            rows.append((stem, name, label, format_interval(difference)))
            records.append(
                {"protocol": stem, "row": name, "other": label}
                | interval_record("difference", difference)
            )
    notes = (
        "Mean reward of the row minus the other file's row on the same episodes, over seeds, "
        f"the interval a paired, crossed bootstrap ({spec.bootstrap.confidence:.0%}, "
        f"{spec.bootstrap.reps} resamples); n/a where the two datasets hold other plans of the "
        "protocol's split (other training plans, for the paper's protocol).",
    )
    return Table(
        "comparison",
        f"Rows of other ablation files, paired ({spec.experiment})",
        ("protocol", "row", "other row", "row - other row [95 % CI, paired]"),
        tuple(rows),
        tuple(records),
        notes,
    )


def interval_record(key: str, interval: Interval | None) -> dict[str, float | None]:
    """``{key, key_low, key_high}`` of an interval, None for each where there is none."""
    point, low, high = (interval.point, interval.low, interval.high) if interval else (None,) * 3
    return {key: point, f"{key}_low": low, f"{key}_high": high}


def format_interval(interval: Interval | None) -> str:
    if interval is None:
        return "-"
    return f"{interval.point:+.2f} [{interval.low:+.2f}, {interval.high:+.2f}]"


def write_table(out: Path, table: Table) -> None:
    """``<name>.md`` and ``<name>.csv`` of ``table`` under ``out``."""
    (out / f"{table.name}.md").write_text(table.markdown())
    (out / f"{table.name}.csv").write_text(table.csv())


def write_ablation(spec: AblationFile, out: Path) -> list[Table]:
    """Write one table (``.md`` and ``.csv`` under ``out``) per evaluation the fits logged:
    ``ablation`` for the headline split, ``ablation_<stem>`` for the others (the paper's
    protocol, the offline stage), then the ordering, the run diagnostics and the RTG curves;
    the headline first, none before any fit finished."""
    tables = []
    by_stem = read_reports(spec)
    for index, (stem, reports) in enumerate(by_stem.items()):
        first = next(row[0] for row in reports.values() if row)
        name = "" if index == 0 else stem  # the headline split's table is ``ablation``
        tables.append(ablation_table(spec, reports, expert_report(spec, first), name))
    if not tables:
        return []
    out.mkdir(parents=True, exist_ok=True)
    for table in tables:
        write_table(out, table)
    metrics = read_run_metrics(spec)
    for table in (
        ordering_table(spec, by_stem),
        comparison_table(spec, by_stem, compared_reports(spec)),
        diagnostics_table(spec, metrics),
    ):
        if table.rows:
            write_table(out, table)
    curves = rtg_curves(metrics)
    if curves:
        targets = curve_targets(curves)
        matrices = {name: curve_matrix(name, runs, targets) for name, runs in curves.items()}
        drops = {
            name: [run[RTG_DROPS] for run in runs if RTG_DROPS in run]
            for name, runs in metrics.items()
        }
        write_table(out, rtg_table(spec, targets, matrices, drops))
        plot_rtg_curves(np.asarray(targets), matrices, out / "rtg_curve.png")
    return tables
