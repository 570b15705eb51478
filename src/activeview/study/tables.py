"""The paper's Table I, Table II and Figure 3 from evaluation reports, as Markdown, CSV and PNG.

Input is a :class:`~activeview.study.results.Reproduction`: one run result per planned run
(method, category, seed, observation), holding its evaluation report or ``None`` when the run is
missing (crashed, or never ran). A missing run is never dropped silently: a cell built from
fewer seeds than planned says so, a cell without any run reads ``missing``, and every table
lists the missing runs below it.

Statistics over seeds: the mean of the per-seed values and the sample standard deviation
(ddof = 1) of the per-seed values (each seed's value is already a mean over its episodes);
with one seed there is no std and the cell says ``n=1``. The interquartile mean (IQM) and its
95% bootstrap interval pool seeds and episodes (:mod:`activeview.evaluation.statistics`,
hierarchical: seeds, then episodes within each); it needs the per-episode rewards of a report
(``episode_rewards`` of a category's metrics, which every report since they were added has), and
reads ``n/a`` for reports without them. The ordering table gives the steps of the paper's
ordering as paired differences: a study evaluates every method's seed-``s`` run of a category on
the same episodes, so two methods are compared episode by episode.
:mod:`activeview.evaluation.figures` draws the charts.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from activeview.evaluation.figures import plot_grouped_bars, plot_intervals, plot_reward_histograms
from activeview.evaluation.metrics import FAILURE_RETURN, Histogram
from activeview.evaluation.statistics import Interval, interval_estimate, ratio_to_reference
from activeview.study.paper import (
    ABLATION_VARIANTS,
    FIGURE_3_METHODS,
    TABLE_I,
    paper_ratio_to_expert,
)
from activeview.study.results import (
    BootstrapConfig,
    Reproduction,
    RunResult,
    SeedSummary,
    Table,
    display,
    seed_summary,
)

TABLE_METRICS = ("recall", "precision", "reward_mean")  # Table I's columns, as in the paper
ALL = "all"  # the column of every category pooled


def _metric(name: str) -> Callable[[RunResult], float]:
    return lambda run: float(getattr(run.metrics(), name))


def _missing_notes(runs: Sequence[RunResult]) -> list[str]:
    missing = [r for r in runs if r.report is None]
    if not missing:
        return []
    listed = "; ".join(f"{r.label}: {r.reason or 'no finished run'}" for r in missing)
    return [f"missing runs ({len(missing)} of {len(runs)}), not averaged in: {listed}"]


def _seed_note(reproduction: Reproduction) -> str:
    n = len(reproduction.seeds)
    spread = "no std over seeds (n=1)" if n == 1 else "± the sample std over seeds"
    return f"mean over {n} seed{'s' * (n != 1)}, {spread}; each seed's value is over its episodes"


# --- Table I ------------------------------------------------------------------------------------


def table_one(reproduction: Reproduction) -> Table:
    """Recall, precision and reward mean ± std per category for every method (Table I)."""
    header = ["method"]
    for category in reproduction.categories:
        header += [f"{category} recall", f"{category} precision", f"{category} reward"]
    rows, records, used = [], [], []
    for method in reproduction.methods:
        row = [display(method)]
        for category in reproduction.categories:
            runs = reproduction.runs(method, category)
            used += runs
            summaries = {name: seed_summary(runs, _metric(name)) for name in TABLE_METRICS}
            row += [
                summaries["recall"].format(3, spread=False),
                summaries["precision"].format(3, spread=False),
                summaries["reward_mean"].format(2),
            ]
            records.append(_cell_record(method, category, reproduction, summaries, runs))
        rows.append(tuple(row))
    notes = [_seed_note(reproduction), *_missing_notes(used)]
    return Table(
        f"table1{reproduction.suffix}",
        f"Table I: detection results of the motion policies ({reproduction.protocol_name})",
        tuple(header),
        tuple(rows),
        tuple(records),
        tuple(notes),
    )


def _cell_record(
    method: str,
    category: str,
    reproduction: Reproduction,
    summaries: Mapping[str, SeedSummary],
    runs: Sequence[RunResult],
) -> dict[str, Any]:
    record: dict[str, Any] = {
        "method": method,
        "category": category,
        "observation": reproduction.observations[method],
        "seeds": summaries["reward_mean"].n,
        "seeds_planned": len(runs),
    }
    for name, summary in summaries.items():
        record[f"{name.removesuffix('_mean')}_mean"] = summary.mean
        record[f"{name.removesuffix('_mean')}_std"] = summary.std
    record["missing_seeds"] = " ".join(str(r.seed) for r in runs if r.report is None)
    return record


# --- Table II -----------------------------------------------------------------------------------


def table_two(reproduction: Reproduction) -> Table | None:
    """Reward mean ± std of the ablation method per category and observation variant."""
    if reproduction.ablation_method is None or not reproduction.ablation:
        return None
    method = reproduction.ablation_method
    variants = [v for v in ABLATION_VARIANTS if v in reproduction.ablation]
    header = ("category", *(ABLATION_VARIANTS[v] for v in variants))
    rows, records, used = [], [], []
    for category in reproduction.categories:
        row = [category]
        for variant in variants:
            observation = reproduction.ablation[variant]
            runs = reproduction.runs(method, category, observation)
            used += runs
            summary = seed_summary(runs, _metric("reward_mean"))
            row.append(summary.format(2))
            records.append(
                {
                    "method": method,
                    "category": category,
                    "variant": variant,
                    "observation": observation,
                    "seeds": summary.n,
                    "seeds_planned": len(runs),
                    "reward_mean": summary.mean,
                    "reward_std": summary.std,
                    "missing_seeds": " ".join(str(r.seed) for r in runs if r.report is None),
                }
            )
        rows.append(tuple(row))
    notes = [
        f"{display(method)} trained on each observation set; {_seed_note(reproduction)}",
        *_missing_notes(used),
    ]
    return Table(
        f"table2{reproduction.suffix}",
        f"Table II: ablation of the observation space ({display(method)}, episode reward; "
        f"{reproduction.protocol_name})",
        header,
        tuple(rows),
        tuple(records),
        tuple(notes),
    )


# --- Figure 3 -----------------------------------------------------------------------------------


def figure_three(reproduction: Reproduction) -> tuple[Table, dict[str, Histogram]]:
    """Share of episodes per episode-reward bin of Figure 3's policies, pooled over categories
    and seeds; also the pooled histograms by display name, for :func:`plot_reward_histograms`."""
    methods = [m for m in FIGURE_3_METHODS if m in reproduction.methods]
    pooled: dict[str, Histogram] = {}
    used: list[RunResult] = []
    edges: list[int] | None = None
    for method in methods:
        runs = [r for c in reproduction.categories for r in reproduction.runs(method, c)]
        used += runs
        histograms = [r.metrics().histogram for r in runs if r.report is not None]
        if not histograms:
            continue
        edges = list(histograms[0].edges)
        counts = np.sum([h.counts for h in histograms], axis=0)
        pooled[display(method)] = Histogram(edges, counts.tolist())
    header = ("episode reward", *(display(m) for m in methods))
    rows, records = [], []
    for b in range(len(edges) - 1 if edges else 0):
        shares = {}
        for method in methods:
            histogram = pooled.get(display(method))
            if histogram is None:
                shares[method] = float("nan")
                continue
            counts = np.asarray(histogram.counts, dtype=np.float64)
            shares[method] = float(counts[b] / max(1.0, counts.sum()))
        last = b == len(edges) - 2
        label = f"[{edges[b]}, {edges[b + 1]}{']' if last else ')'}"
        rows.append((label, *(_percent(shares[m]) for m in methods)))
        records += [
            {"method": m, "low": edges[b], "high": edges[b + 1], "share": shares[m]}
            for m in methods
        ]
    notes = [
        f"share of {reproduction.protocol} episodes per episode-reward bin, pooled over "
        "categories and seeds",
        *_missing_notes(used),
    ]
    if edges is None:
        notes.insert(0, "no run of these policies finished: nothing to plot")
    table = Table(
        f"figure3{reproduction.suffix}",
        f"Figure 3: distribution of episode rewards ({reproduction.protocol_name})",
        header,
        tuple(rows),
        tuple(records),
        tuple(notes),
    )
    return table, pooled


def _percent(share: float) -> str:
    return "missing" if np.isnan(share) else f"{100 * share:.1f}%"


# --- IQM with bootstrap intervals ---------------------------------------------------------------


def episode_scores(runs: Sequence[RunResult], categories: Sequence[str]) -> np.ndarray | None:
    """(seeds, episodes) per-episode rewards of ``runs``, a NaN row per missing run.

    A seed's row joins the episodes of ``categories`` (one run each). None when no run has
    per-episode rewards, or their episode counts differ (not one evaluation protocol).
    """
    rows: list[np.ndarray | None] = []
    for seed in sorted({r.seed for r in runs}):
        parts = [r for r in runs if r.seed == seed and r.category in categories]
        if len(parts) < len(categories) or any(r.report is None for r in parts):
            rows.append(None)
            continue
        rewards = [r.metrics().episode_rewards for r in parts]
        if any(x is None for x in rewards):
            return None
        rows.append(np.concatenate([np.asarray(x, dtype=np.float64) for x in rewards]))
    present = [row for row in rows if row is not None]
    if not present or len({row.size for row in present}) > 1:
        return None
    width = present[0].size
    return np.stack([np.full(width, np.nan) if row is None else row for row in rows])


def _format_interval(interval: Interval | None, digits: int = 2) -> str:
    if interval is None:
        return "n/a"
    return f"{interval.point:.{digits}f} [{interval.low:.{digits}f}, {interval.high:.{digits}f}]"


def _interval(
    scores: np.ndarray | None, bootstrap: BootstrapConfig, missing: bool
) -> Interval | None:
    if scores is None or np.isnan(scores).all():
        return None
    return interval_estimate(
        scores,
        "iqm",
        bootstrap.reps,
        bootstrap.confidence,
        bootstrap.seed,
        allow_missing=missing,
    )


def iqm_table(reproduction: Reproduction, bootstrap: BootstrapConfig) -> Table:
    """IQM of the episode reward with its bootstrap interval, per category and pooled."""
    columns = [*reproduction.categories, ALL]
    header = ("method", *columns)
    rows, records, used, unrecorded = [], [], [], []
    for method in reproduction.methods:
        row = [display(method)]
        for column in columns:
            categories = reproduction.categories if column == ALL else (column,)
            runs = [r for c in categories for r in reproduction.runs(method, c)]
            if column != ALL:
                used += runs
            scores = episode_scores(runs, categories)
            if scores is None and any(r.report is not None for r in runs) and column != ALL:
                unrecorded.append(display(method))
            interval = _interval(scores, bootstrap, missing=True)
            row.append(_format_interval(interval))
            records.append(_interval_record(method, column, interval, len(reproduction.seeds)))
        rows.append(tuple(row))
    level = round(100 * bootstrap.confidence)
    notes = [
        f"interquartile mean of the episode reward [{level}% percentile bootstrap interval, "
        f"{bootstrap.reps} resamples of seeds, then episodes within each seed]",
        f"'{ALL}' joins each seed's episodes of every category (a seed missing any is left out)",
    ]
    if unrecorded:
        names = ", ".join(dict.fromkeys(unrecorded))
        notes.append(f"n/a: no per-episode rewards in the reports of {names}")
    notes += _missing_notes(used)
    return Table(
        f"iqm{reproduction.suffix}",
        f"Interquartile mean of the episode reward with {level}% bootstrap intervals "
        f"({reproduction.protocol_name})",
        header,
        tuple(rows),
        tuple(records),
        tuple(notes),
    )


def _interval_record(
    method: str, column: str, interval: Interval | None, planned: int
) -> dict[str, Any]:
    nan = float("nan")
    return {
        "method": method,
        "category": column,
        "point": nan if interval is None else interval.point,
        "low": nan if interval is None else interval.low,
        "high": nan if interval is None else interval.high,
        "seeds": 0 if interval is None else interval.n_runs,
        "seeds_planned": planned,
    }


# --- The paper side by side, as ratios to the Expert --------------------------------------------


@dataclass(frozen=True)
class Ratio:
    point: float
    low: float = float("nan")
    high: float = float("nan")


def expert_ratio(
    reproduction: Reproduction, method: str, category: str, bootstrap: BootstrapConfig
) -> Ratio | None:
    """Mean episode reward of ``method`` over the Expert's in ``category``, with an interval
    when both have per-episode rewards; None when either has no run."""
    runs = reproduction.runs(method, category)
    expert = reproduction.runs("expert", category)
    ours = seed_summary(runs, _metric("reward_mean"))
    reference = seed_summary(expert, _metric("reward_mean"))
    if ours.n == 0 or reference.n == 0 or reference.mean <= 0:
        return None
    if method == "expert":
        return Ratio(1.0)  # by definition; resampling it against itself means nothing
    scores = episode_scores(runs, (category,))
    reference_scores = episode_scores(expert, (category,))
    if scores is None or reference_scores is None:
        return Ratio(ours.mean / reference.mean)
    interval = ratio_to_reference(
        scores,
        reference_scores,
        "mean",
        bootstrap.reps,
        bootstrap.confidence,
        bootstrap.seed,
        allow_missing=True,
    )
    return Ratio(interval.point, interval.low, interval.high)


def paper_comparison(reproduction: Reproduction, bootstrap: BootstrapConfig) -> Table | None:
    """Reward ratios to the Expert, ours beside the paper's (Table I), with ranks."""
    if "expert" not in reproduction.methods:
        return None
    methods = [m for m in reproduction.methods if m in TABLE_I]
    categories = [c for c in reproduction.categories if c in TABLE_I["expert"]]
    ours: dict[str, dict[str, Ratio | None]] = {
        m: {c: expert_ratio(reproduction, m, c, bootstrap) for c in categories} for m in methods
    }
    paper = {m: {c: paper_ratio_to_expert(m, c) for c in categories} for m in methods}
    ours_mean = {m: _mean_ratio(ours[m].values()) for m in methods}
    paper_mean = {m: float(np.mean(list(paper[m].values()))) for m in methods}
    ours_rank, paper_rank = _ranks(ours_mean), _ranks(paper_mean)
    failures = {m: {c: _failure_rate(reproduction, m, c) for c in categories} for m in methods}
    failure_mean = {m: _mean_or_nan(failures[m].values()) for m in methods}
    header = ("method", *categories, "mean", "rank", "failure rate", "x Expert's failures")
    rows, records = [], []
    for method in methods:
        row = [display(method)]
        for category in categories:
            ratio = ours[method][category]
            row.append(f"{_format_ratio(ratio)} / {paper[method][category]:.2f}")
            records.append(
                _ratio_record(method, category, ratio, paper[method][category])
                | {"failure_rate": failures[method][category]}
            )
        mean = ours_mean[method]
        row.append(f"{'missing' if np.isnan(mean) else f'{mean:.2f}'} / {paper_mean[method]:.2f}")
        row.append(f"{ours_rank.get(method, '-')} / {paper_rank[method]}")
        failure, expert_failure = failure_mean[method], failure_mean.get("expert", float("nan"))
        row.append("missing" if np.isnan(failure) else f"{failure:.3f}")
        row.append(_failure_share(failure, expert_failure))
        records.append(
            _ratio_record(method, "mean", Ratio(mean), paper_mean[method])
            | {"failure_rate": failure}
        )
        rows.append(tuple(row))
    notes = [
        "ours / the paper's Table I: mean episode reward over the Expert's in the same category "
        "(absolute rewards do not transfer between worlds); ours with its 95% bootstrap interval "
        "where per-episode rewards are recorded",
        "rank: by the mean ratio over the categories, 1 = best (ours / paper)",
        f"failure rate: share of episodes with a return below {FAILURE_RETURN}, the mean over "
        "categories of the mean over seeds (ours only: the paper gives no failure rates per "
        "method); x Expert's: over the Expert's",
        *_missing_notes([r for m in methods for c in categories for r in reproduction.runs(m, c)]),
    ]
    return Table(
        f"paper_comparison{reproduction.suffix}",
        f"Ratio to the Expert, this reproduction / the paper ({reproduction.protocol_name})",
        header,
        tuple(rows),
        tuple(records),
        tuple(notes),
    )


def _failure_rate(reproduction: Reproduction, method: str, category: str) -> float:
    """The mean over seeds of ``method``'s failure rate in ``category``; NaN without a run."""
    summary = seed_summary(reproduction.runs(method, category), _metric("failure_rate"))
    return float("nan") if summary.n == 0 else summary.mean


def _mean_or_nan(values: Iterable[float]) -> float:
    """The mean; NaN when any value is NaN (a category without a run) or there are none."""
    values = list(values)
    return float(np.mean(values)) if values else float("nan")


def _failure_share(failure: float, expert: float) -> str:
    """A failure rate over the Expert's; n/a when the Expert never fails."""
    if np.isnan(failure) or np.isnan(expert):
        return "missing"
    return "n/a" if expert == 0 else f"{failure / expert:.2f}x"


def _mean_ratio(ratios: Iterable[Ratio | None]) -> float:
    """The mean over categories; undefined (NaN) when any category has no ratio."""
    ratios = list(ratios)
    if not ratios or any(r is None for r in ratios):
        return float("nan")
    return float(np.mean([r.point for r in ratios]))


def _ranks(values: Mapping[str, float]) -> dict[str, int]:
    ranked = sorted((v, m) for m, v in values.items() if not np.isnan(v))
    return {m: i + 1 for i, (_, m) in enumerate(reversed(ranked))}


def _format_ratio(ratio: Ratio | None) -> str:
    if ratio is None:
        return "missing"
    if np.isnan(ratio.low):
        return f"{ratio.point:.2f}"
    return f"{ratio.point:.2f} [{ratio.low:.2f}, {ratio.high:.2f}]"


def _ratio_record(method: str, category: str, ratio: Ratio | None, paper: float) -> dict[str, Any]:
    nan = float("nan")
    return {
        "method": method,
        "category": category,
        "ratio": nan if ratio is None else ratio.point,
        "low": nan if ratio is None else ratio.low,
        "high": nan if ratio is None else ratio.high,
        "paper_ratio": paper,
    }


# --- The paper's ordering, paired ---------------------------------------------------------------

# (better, worse) as the paper's effect claims them: DT-Online-Expert > DT-Offline >
# DT-Online-Random, the two ends, and DT-Online-Expert against the Expert it started from.
ORDERING_STEPS = (
    ("dt-online-expert", "dt-offline"),
    ("dt-offline", "dt-online-random"),
    ("dt-online-expert", "dt-online-random"),
    ("dt-online-expert", "expert"),
)


def _episode_key(run: RunResult) -> tuple[Any, ...] | None:
    """The run's :meth:`EvaluationReport.episode_key`; None for a missing run or one without
    per-episode rewards."""
    if run.report is None or run.metrics().episode_rewards is None:
        return None
    return run.report.episode_key()


def seed_differences(
    reproduction: Reproduction, better: str, worse: str, categories: Sequence[str]
) -> np.ndarray | None:
    """(seeds, episodes) per-episode rewards of ``better`` minus ``worse``, seed by seed: a
    study evaluates every method's seed-``s`` run on the same episodes. A NaN row where either
    run is missing; None where a seed's two runs saw other episodes, or none has rewards."""
    rows = []
    for seed in reproduction.seeds:
        parts = []
        for category in categories:
            pair = [
                next((r for r in reproduction.runs(method, category) if r.seed == seed), None)
                for method in (better, worse)
            ]
            keys = [None if r is None else _episode_key(r) for r in pair]
            if None in keys:
                break
            if keys[0] != keys[1]:
                return None
            rewards = [np.asarray(r.metrics().episode_rewards, dtype=np.float64) for r in pair]
            parts.append(rewards[0] - rewards[1])
        rows.append(np.concatenate(parts) if len(parts) == len(categories) else None)
    present = [row for row in rows if row is not None]
    if not present or len({row.size for row in present}) > 1:
        return None
    width = present[0].size
    return np.stack([np.full(width, np.nan) if row is None else row for row in rows])


def ordering_table(reproduction: Reproduction, bootstrap: BootstrapConfig) -> Table | None:
    """Each step of :data:`ORDERING_STEPS` the study ran both methods of, per category and
    pooled: the difference in mean episode reward with a paired interval."""
    steps = [s for s in ORDERING_STEPS if set(s) <= set(reproduction.methods)]
    if not steps:
        return None
    columns = [*reproduction.categories, ALL]
    rows, records = [], []
    for better, worse in steps:
        row = [f"{display(better)} - {display(worse)}"]
        for column in columns:
            categories = reproduction.categories if column == ALL else (column,)
            differences = seed_differences(reproduction, better, worse, categories)
            interval = None
            if differences is not None:
                interval = interval_estimate(
                    differences,
                    "mean",
                    bootstrap.reps,
                    bootstrap.confidence,
                    bootstrap.seed,
                    allow_missing=True,
                )
            row.append(
                "n/a"
                if interval is None
                else f"{interval.point:+.2f} [{interval.low:+.2f}, {interval.high:+.2f}]"
            )
            record = _interval_record(better, column, interval, len(reproduction.seeds))
            records.append(record | {"minus": worse})
        rows.append(tuple(row))
    level = round(100 * bootstrap.confidence)
    notes = [
        f"difference in mean episode reward [{level}% percentile bootstrap interval, "
        f"{bootstrap.reps} resamples of seeds, then episodes within each seed] of the "
        "per-episode differences: both methods' seed-s runs are evaluated on the same episodes, "
        "so an episode's difficulty drops out of the comparison; a step is apart when its "
        "interval excludes 0",
        f"'{ALL}' joins each seed's episodes of every category (a seed missing any is left out)",
        "n/a: no per-episode rewards, or the two methods' runs were evaluated on other episodes",
    ]
    return Table(
        f"ordering{reproduction.suffix}",
        f"The paper's ordering, paired on the same episodes ({reproduction.protocol_name})",
        ("step", *columns),
        tuple(rows),
        tuple(records),
        tuple(notes),
    )


# --- Writing ------------------------------------------------------------------------------------


def write_tables(
    reproduction: Reproduction, out: str | Path, bootstrap: BootstrapConfig = BootstrapConfig()
) -> list[Path]:
    """Every table as ``<name>.md``, ``<name>.csv`` and ``<name>.png`` under ``out``, plus
    ``tables.md`` with all of them; returns the paths written. The files of a protocol other
    than ``test`` carry its :attr:`Reproduction.suffix` (``table1_train_heldout.md``)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figure3, pooled = figure_three(reproduction)
    drawn: list[tuple[Table | None, Callable[[Reproduction, Table, Path], Path]]] = [
        (table_one(reproduction), _draw_table_one),
        (table_two(reproduction), _draw_table_two),
        (figure3, lambda _r, _t, path: plot_reward_histograms(pooled, path)),
        (iqm_table(reproduction, bootstrap), _draw_iqm),
        (paper_comparison(reproduction, bootstrap), _draw_comparison),
        (ordering_table(reproduction, bootstrap), _draw_ordering),
    ]
    written, markdown = [], []
    for table, draw in drawn:
        if table is None:
            continue
        for suffix, text in ((".md", table.markdown()), (".csv", table.csv())):
            path = out / f"{table.name}{suffix}"
            path.write_text(text)
            written.append(path)
        written.append(draw(reproduction, table, out / f"{table.name}.png"))
        markdown.append(table.markdown())
    summary = out / f"tables{reproduction.suffix}.md"
    summary.write_text("\n".join(markdown))
    return [*written, summary]


def _draw_table_one(reproduction: Reproduction, _table: Table, path: Path) -> Path:
    series = {
        display(method): _bars([reproduction.runs(method, c) for c in reproduction.categories])
        for method in reproduction.methods
    }
    ylabel = "episode reward (mean ± std over seeds)"
    return plot_grouped_bars(reproduction.categories, series, path, ylabel)


def _draw_table_two(reproduction: Reproduction, _table: Table, path: Path) -> Path:
    method, categories = reproduction.ablation_method, reproduction.categories
    series = {
        ABLATION_VARIANTS[v]: _bars(
            [reproduction.runs(method, c, reproduction.ablation[v]) for c in categories]
        )
        for v in ABLATION_VARIANTS
        if v in reproduction.ablation
    }
    ylabel = f"{display(method)} episode reward"
    return plot_grouped_bars(reproduction.categories, series, path, ylabel)


def _bars(cells: Sequence[Sequence[RunResult]]) -> tuple[list[float], list[float]]:
    """(means, stds) over seeds of the reward of each cell's runs."""
    summaries = [seed_summary(runs, _metric("reward_mean")) for runs in cells]
    return [s.mean for s in summaries], [s.std for s in summaries]


def _draw_iqm(_reproduction: Reproduction, table: Table, path: Path) -> Path:
    pooled = [r for r in table.records if r["category"] == ALL]
    return plot_intervals(
        [display(r["method"]) for r in pooled],
        [(r["point"], r["low"], r["high"]) for r in pooled],
        path,
        "IQM of the episode reward, all categories (95% CI)",
    )


def _draw_comparison(_reproduction: Reproduction, table: Table, path: Path) -> Path:
    means = [r for r in table.records if r["category"] == "mean"]
    return plot_intervals(
        [display(r["method"]) for r in means],
        [(r["ratio"], r["low"], r["high"]) for r in means],
        path,
        "mean ratio to the Expert over the categories",
        [r["paper_ratio"] for r in means],
        "paper (Table I)",
    )


def _draw_ordering(_reproduction: Reproduction, table: Table, path: Path) -> Path:
    pooled = [r for r in table.records if r["category"] == ALL]
    return plot_intervals(
        [f"{display(r['method'])} - {display(r['minus'])}" for r in pooled],
        [(r["point"], r["low"], r["high"]) for r in pooled],
        path,
        "reward difference, all categories (95% CI, paired)",
        no_effect=0.0,
    )
