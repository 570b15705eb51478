"""Which of a scene bank's initial episodes belong to a room category and an evaluation split.

The evaluation splits are the dataset's splits (``train``, ``val``, ``test``: floor plans) plus
``train-heldout``, the paper's protocol: episodes of the *training* plans whose start pose no
training trajectory ever starts from. A fraction of every training plan's start poses is held
out, each decided alone by a stable hash of (plan name, pose index within the plan), so the
held-out set depends neither on the categories selected, the seed, nor the number of plans, and
a smaller fraction holds out a subset of a larger one's. ``train`` is then the training starts
only: the episodes of the training plans whose start pose is not held out.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence

import numpy as np

from activeview.data.bank import SceneBank
from activeview.utils.errors import ConfigError
from activeview.world.catalog import CATEGORIES, category_index
from activeview.world.config import SPLITS

HELDOUT_SPLIT = "train-heldout"
EVALUATION_SPLITS: tuple[str, ...] = (*SPLITS, HELDOUT_SPLIT)
# Share of each training plan's start poses kept for the paper's protocol (data.heldout_fraction).
DEFAULT_HELDOUT_FRACTION = 0.2


def plan_split(plan_name: str) -> str:
    """Split of a floor plan named ``"<category>/<split>-<index>"``."""
    return plan_name.split("/", 1)[1].rsplit("-", 1)[0]


def bank_splits(bank: SceneBank) -> tuple[str, ...]:
    """The splits a bank holds, sorted."""
    return tuple(sorted({plan_split(name) for name in bank.plan_names}))


def stored_split(split: str) -> str:
    """The dataset split whose plan files hold an evaluation split's episodes."""
    if split not in EVALUATION_SPLITS:
        raise ConfigError(
            f"unknown split {split!r}: expected one of {', '.join(EVALUATION_SPLITS)}"
        )
    return "train" if split == HELDOUT_SPLIT else split


def check_heldout_fraction(fraction: float, key: str = "data.heldout_fraction") -> None:
    if not 0.0 <= fraction < 1.0:
        raise ConfigError(f"{key} must be in [0, 1), got {fraction}")


def is_heldout_pose(plan_name: str, pose: int, fraction: float) -> bool:
    """Whether start pose ``pose`` (index within its plan) of ``plan_name`` is held out: the
    first 8 bytes of sha256(``"<plan name>:<pose>"``), read as a fraction of 2**64, are below
    ``fraction``."""
    digest = hashlib.sha256(f"{plan_name}:{pose}".encode()).digest()
    return int.from_bytes(digest[:8], "big") < fraction * 2**64


def heldout_episodes(bank: SceneBank, fraction: float = DEFAULT_HELDOUT_FRACTION) -> np.ndarray:
    """(E,) bool: whether each episode starts from a held-out pose of a training plan (every
    episode of such a pose, whatever its target, is held out)."""
    check_heldout_fraction(fraction)
    plan = bank.episode_plan()
    train_plan = np.array([plan_split(name) == "train" for name in bank.plan_names], dtype=bool)
    local = bank.episodes.pose - bank.pose_offset[plan]
    held = np.zeros(len(bank.episodes), dtype=bool)
    for i in np.flatnonzero(train_plan[plan]):
        held[i] = is_heldout_pose(bank.plan_names[plan[i]], int(local[i]), fraction)
    return held


def episode_categories(bank: SceneBank) -> np.ndarray:
    """(E,) category index of every initial episode."""
    return bank.plan_category[bank.episode_plan()].astype(np.int64)


def episode_ids(
    bank: SceneBank,
    categories: Sequence[str] | None = None,
    split: str | None = None,
    heldout_fraction: float = DEFAULT_HELDOUT_FRACTION,
) -> np.ndarray:
    """Ids (indices into ``bank.episodes``) of the episodes in ``categories`` and ``split``
    (an evaluation split), possibly none. ``None`` keeps every category or split."""
    plan_ok = np.ones(bank.n_plans, dtype=bool)
    if categories is not None:
        wanted = [category_index(name) for name in categories]
        plan_ok &= np.isin(bank.plan_category, wanted)
    if split is not None:
        stored = stored_split(split)
        plan_ok &= np.array([plan_split(name) == stored for name in bank.plan_names], dtype=bool)
    keep = plan_ok[bank.episode_plan()]
    if split in ("train", HELDOUT_SPLIT):
        held = heldout_episodes(bank, heldout_fraction)
        keep &= held if split == HELDOUT_SPLIT else ~held
    return np.flatnonzero(keep)


def select_episodes(
    bank: SceneBank,
    categories: Sequence[str] | None = None,
    split: str | None = None,
    heldout_fraction: float = DEFAULT_HELDOUT_FRACTION,
) -> np.ndarray:
    """:func:`episode_ids`, where an empty selection is an error that names what the bank
    holds, since an environment without episodes cannot reset."""
    ids = episode_ids(bank, categories, split, heldout_fraction)
    if ids.size == 0:
        held = sorted({CATEGORIES[c] for c in bank.plan_category[bank.episode_plan()]})
        raise ConfigError(
            f"no episodes for categories={list(categories) if categories else 'all'}, "
            f"split={split or 'all'} in this scene bank (it holds episodes of categories "
            f"{held or 'none'}, splits {list(bank_splits(bank))})"
            + (
                f"; data.heldout_fraction {heldout_fraction} holds out too few training starts"
                if split == HELDOUT_SPLIT
                else ""
            )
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
