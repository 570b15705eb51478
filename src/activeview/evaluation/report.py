"""The evaluation report: a policy's metrics per room category and over all episodes.

Every consumer reads this one type: ``activeview evaluate --json`` writes it, ``activeview fit``
logs it (``<split>/<metric>``), validation (``val/...``) and the online stage (``online/...``)
log its :meth:`EvaluationReport.metrics`, and the study's tables read it back from MLflow.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from activeview.data.bank import SceneBank
from activeview.envs.episodes import episode_categories
from activeview.evaluation.metrics import Metrics, compute_metrics
from activeview.evaluation.rollout import Rollout
from activeview.world.catalog import CATEGORIES


@dataclass(frozen=True)
class EvaluationReport:
    """Metrics of ``policy`` on episodes of ``split``, per category present and overall.

    ``seed`` and ``episodes_available`` (the split's episode pool) are set by an evaluation of
    sampled episodes; ``heldout_fraction`` by one of ``train`` or ``train-heldout`` (the share
    of training starts held out); ``checkpoint`` names the file a trained policy came from,
    and ``transfer`` the checkpoint's world and the evaluated one when they differ (a transfer
    test, :func:`activeview.training.checkpoints.transfer_record`).
    """

    policy: str
    split: str
    horizon: int
    categories: dict[str, Metrics]
    overall: Metrics
    seed: int | None = None
    episodes_available: int | None = None
    checkpoint: str | None = None
    heldout_fraction: float | None = None
    transfer: dict[str, Any] | None = None

    def metrics(self, prefix: str, per_category: bool = True) -> dict[str, float]:
        """Every scalar metric as ``<prefix>/<metric>``, and ``<prefix>/<category>/<metric>``."""
        flat = {f"{prefix}/{name}": value for name, value in self.overall.scalars().items()}
        if per_category:
            for category, metrics in self.categories.items():
                flat |= {f"{prefix}/{category}/{k}": v for k, v in metrics.scalars().items()}
        return flat

    def episode_key(self) -> tuple[Any, ...]:
        """What fixes the episodes evaluated: split, sampling seed, held-out share and the
        count per category. Two reports with equal keys rolled out the same episodes."""
        counts = tuple((name, m.episodes) for name, m in self.categories.items())
        return self.split, self.seed, self.heldout_fraction, counts

    def renamed(self, policy: str, checkpoint: str | None = None) -> EvaluationReport:
        return dataclasses.replace(self, policy=policy, checkpoint=checkpoint or self.checkpoint)

    def to_json(self) -> dict[str, Any]:
        """The JSON form (``activeview evaluate --json``); unset optional fields are left out."""
        data = dataclasses.asdict(self)
        return {key: value for key, value in data.items() if value is not None}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> EvaluationReport:
        categories = {name: Metrics.from_json(m) for name, m in data["categories"].items()}
        return cls(
            policy=str(data["policy"]),
            split=str(data["split"]),
            horizon=int(data["horizon"]),
            categories=categories,
            overall=Metrics.from_json(data["overall"]),
            seed=data.get("seed"),
            episodes_available=data.get("episodes_available"),
            checkpoint=data.get("checkpoint"),
            heldout_fraction=data.get("heldout_fraction"),
            transfer=data.get("transfer"),
        )


def summarize(bank: SceneBank, records: Rollout, policy: str, split: str) -> EvaluationReport:
    """The report of ``records``: metrics per room category present and over all episodes."""
    category = episode_categories(bank)[records.episode]
    return EvaluationReport(
        policy=policy,
        split=split,
        horizon=int(records.reward.shape[1]),
        categories={
            CATEGORIES[c]: compute_metrics(records.take(category == c)) for c in np.unique(category)
        },
        overall=compute_metrics(records),
    )

