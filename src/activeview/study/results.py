"""The study's data model: planned runs with their reports, and what a result table holds.

A :class:`Reproduction` is every planned run of a study (method, category, seed, observation)
with its :class:`EvaluationReport`, or ``None`` when the run is missing (crashed, or never ran).
The table builders (:mod:`activeview.study.tables`) read it; nothing here computes a table.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from activeview.evaluation.metrics import Metrics
from activeview.evaluation.report import EvaluationReport
from activeview.study.paper import METHOD_NAMES

# How a table names the protocol (evaluation split) its reports come from.
PROTOCOL_NAMES = {
    "test": "unseen test floor plans",
    "val": "validation floor plans",
    "train": "training floor plans, training starts",
    "train-heldout": "training floor plans, held-out starts: the paper's protocol",
}


@dataclass(frozen=True)
class RunResult:
    """One planned run and what it produced."""

    method: str
    category: str
    seed: int
    observation: str  # the run's observation tag, e.g. "rgb+depth+target+class"
    report: EvaluationReport | None  # None: the run is missing
    reason: str = ""  # why it is missing (e.g. "exit code 1: <its last error line>")

    @property
    def label(self) -> str:
        return f"{display(self.method)} {self.category} seed {self.seed} ({self.observation})"

    def metrics(self) -> Metrics:
        """This run's metrics of its own category."""
        if self.report is None:
            raise ValueError(f"{self.label} is missing")
        return self.report.categories[self.category]


@dataclass(frozen=True)
class Reproduction:
    """All planned runs and the roles they play in the tables."""

    results: tuple[RunResult, ...]
    methods: tuple[str, ...]  # Table I's rows (method tags), in order
    categories: tuple[str, ...]
    seeds: tuple[int, ...]
    observations: dict[str, str]  # method -> observation tag of its Table I runs
    ablation_method: str | None = None
    ablation: dict[str, str] = field(default_factory=dict)  # variant -> observation tag
    protocol: str = "test"  # the evaluation split of every report

    @property
    def protocol_name(self) -> str:
        return f"protocol {self.protocol}: {PROTOCOL_NAMES[self.protocol]}"

    @property
    def suffix(self) -> str:
        """What the table files of a protocol other than ``test`` carry after their name."""
        return "" if self.protocol == "test" else "_" + self.protocol.replace("-", "_")

    def runs(self, method: str, category: str, observation: str | None = None) -> list[RunResult]:
        """The planned runs of a cell, one per seed (missing ones included)."""
        observation = self.observations[method] if observation is None else observation
        return [
            r
            for r in self.results
            if (r.method, r.category, r.observation) == (method, category, observation)
        ]

    @property
    def missing(self) -> list[RunResult]:
        return [r for r in self.results if r.report is None]


@dataclass(frozen=True)
class BootstrapConfig:
    reps: int = 2000
    confidence: float = 0.95
    seed: int = 0


@dataclass(frozen=True)
class SeedSummary:
    """A metric over the seeds of one cell: the values of the runs that exist."""

    values: tuple[float, ...]
    planned: int

    @property
    def n(self) -> int:
        return len(self.values)

    @property
    def mean(self) -> float:
        return float(np.mean(self.values)) if self.values else float("nan")

    @property
    def std(self) -> float:
        return float(np.std(self.values, ddof=1)) if self.n >= 2 else float("nan")

    def format(self, digits: int = 2, spread: bool = True) -> str:
        if self.n == 0:
            return "missing"
        text = f"{self.mean:.{digits}f}"
        if spread and self.n >= 2:
            text += f" ± {self.std:.{digits}f}"
        if self.n < self.planned:
            return f"{text} ({self.n}/{self.planned} seeds)"
        return f"{text} (n=1)" if spread and self.n == 1 else text


@dataclass(frozen=True)
class Table:
    """A result table: formatted cells for Markdown, numbers for CSV, and notes."""

    name: str  # file stem under the output folder
    title: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    records: tuple[dict[str, Any], ...]  # one CSV row each
    notes: tuple[str, ...] = ()

    def markdown(self) -> str:
        lines = [
            f"### {self.title}",
            "",
            _md_row(self.header),
            _md_row(("---",) * len(self.header)),
        ]
        lines += [_md_row(row) for row in self.rows]
        if self.notes:
            lines += ["", *(f"- {note}" for note in self.notes)]
        return "\n".join(lines) + "\n"

    def csv(self) -> str:
        if not self.records:
            return ""
        columns = list(dict.fromkeys(key for record in self.records for key in record))
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows(self.records)
        return buffer.getvalue()


def display(method: str) -> str:
    """The paper's name of a method tag (the tag itself for methods the paper has not)."""
    return METHOD_NAMES.get(method, method)


def seed_summary(runs: Sequence[RunResult], value: Callable[[RunResult], float]) -> SeedSummary:
    return SeedSummary(tuple(value(r) for r in runs if r.report is not None), len(runs))


def _metric(name: str) -> Callable[[RunResult], float]:
    return lambda run: float(run.metrics()[name])


def _md_row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"
