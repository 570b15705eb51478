"""Which of a scene bank's initial episodes belong to a room category and a dataset split."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from activeview.data.bank import SceneBank
from activeview.utils.errors import ConfigError
from activeview.world.catalog import CATEGORIES, category_index


def plan_split(plan_name: str) -> str:
    """Split of a floor plan named ``"<category>/<split>-<index>"``."""
    return plan_name.split("/", 1)[1].rsplit("-", 1)[0]


def bank_splits(bank: SceneBank) -> tuple[str, ...]:
    """The splits a bank holds, sorted."""
    return tuple(sorted({plan_split(name) for name in bank.plan_names}))


def episode_categories(bank: SceneBank) -> np.ndarray:
    """(E,) category index of every initial episode."""
    return bank.plan_category[bank.episode_plan()].astype(np.int64)


def select_episodes(
    bank: SceneBank,
    categories: Sequence[str] | None = None,
    split: str | None = None,
) -> np.ndarray:
    """Ids (indices into ``bank.episodes``) of the episodes in ``categories`` and ``split``.

    ``None`` keeps every category or split. An empty selection is an error that names what
    the bank holds, since an environment without episodes cannot reset.
    """
    plan_ok = np.ones(bank.n_plans, dtype=bool)
    if categories is not None:
        wanted = [category_index(name) for name in categories]
        plan_ok &= np.isin(bank.plan_category, wanted)
    if split is not None:
        plan_ok &= np.array([plan_split(name) == split for name in bank.plan_names], dtype=bool)
    ids = np.flatnonzero(plan_ok[bank.episode_plan()])
    if ids.size == 0:
        held = sorted({CATEGORIES[c] for c in bank.plan_category[bank.episode_plan()]})
        raise ConfigError(
            f"no episodes for categories={list(categories) if categories else 'all'}, "
            f"split={split or 'all'} in this scene bank (it holds episodes of categories "
            f"{held or 'none'}, splits {list(bank_splits(bank))})"
        )
    return ids


def check_episode_ids(requested: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """``requested`` as int64 episode ids; a ValueError names one that is not in ``allowed``."""
    ids = np.asarray(requested)
    if not np.issubdtype(ids.dtype, np.integer):
        raise ValueError(
            f"episode_id must be integers (indices into the bank's episodes), got {requested!r}"
        )
    outside = ids[~np.isin(ids, allowed)]
    if outside.size:
        raise ValueError(
            f"episode_id {outside[0]} is not one of this env's {allowed.size} episodes "
            f"(bank episode ids {allowed.min()}..{allowed.max()})"
        )
    return ids.astype(np.int64)
