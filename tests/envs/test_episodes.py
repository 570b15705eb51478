"""The held-out training starts of the paper's protocol (split ``train-heldout``)."""

from __future__ import annotations

import numpy as np
import pytest

from activeview.data import load_bank
from activeview.envs.episodes import (
    HELDOUT_SPLIT,
    episode_ids,
    heldout_episodes,
    is_heldout_pose,
    plan_split,
    select_episodes,
)
from activeview.utils.errors import ConfigError


def starts(bank, ids: np.ndarray) -> set[tuple[str, int]]:
    """(plan name, pose index within the plan) of each episode's start."""
    pose = bank.episodes.pose[ids]
    plan = bank.pose_plan[pose]
    local = pose - bank.pose_offset[plan]
    return {(bank.plan_names[p], int(q)) for p, q in zip(plan, local, strict=True)}


@pytest.fixture(scope="module")
def tiny_bank(tiny_dataset):
    return load_bank(tiny_dataset, images=False)


def test_train_and_heldout_split_the_training_plans_starts(tiny_bank) -> None:
    train = select_episodes(tiny_bank, split="train")
    held = select_episodes(tiny_bank, split=HELDOUT_SPLIT)
    train_plans = [i for i, name in enumerate(tiny_bank.plan_names) if plan_split(name) == "train"]
    every = np.flatnonzero(np.isin(tiny_bank.episode_plan(), train_plans))
    assert np.intersect1d(train, held).size == 0
    np.testing.assert_array_equal(np.union1d(train, held), every)
    # Disjoint by start pose, not just by episode: no pose starts both a training and a
    # held-out episode (a pose with several targets is held out for all of them).
    assert starts(tiny_bank, train).isdisjoint(starts(tiny_bank, held))
    assert all(is_heldout_pose(name, pose, 0.2) for name, pose in starts(tiny_bank, held))
    assert 0.1 < held.size / every.size < 0.35  # 31 of 121 on the tiny world


def test_the_heldout_set_depends_on_the_plan_and_pose_only(tiny_dataset, tiny_bank) -> None:
    held = starts(tiny_bank, select_episodes(tiny_bank, split=HELDOUT_SPLIT))
    kitchen = load_bank(tiny_dataset, ["kitchen"], splits=["train"], images=False)
    held_kitchen = starts(kitchen, select_episodes(kitchen, split=HELDOUT_SPLIT))
    assert held_kitchen == {start for start in held if start[0].startswith("kitchen/")}
    assert held_kitchen  # the selection above is not vacuous
    np.testing.assert_array_equal(heldout_episodes(tiny_bank), heldout_episodes(tiny_bank))


def test_a_smaller_fraction_holds_out_a_subset(tiny_bank) -> None:
    small, large = (set(episode_ids(tiny_bank, None, HELDOUT_SPLIT, f)) for f in (0.1, 0.5))
    assert small < large
    assert episode_ids(tiny_bank, None, HELDOUT_SPLIT, 0.0).size == 0
    train = select_episodes(tiny_bank, split="train", heldout_fraction=0.0)
    assert train.size == len(
        small | set(select_episodes(tiny_bank, split="train", heldout_fraction=0.1))
    )


@pytest.mark.parametrize("fraction", [-0.1, 1.0])
def test_a_fraction_outside_0_1_is_refused(tiny_bank, fraction: float) -> None:
    with pytest.raises(ConfigError, match=r"data.heldout_fraction must be in \[0, 1\)"):
        select_episodes(tiny_bank, split=HELDOUT_SPLIT, heldout_fraction=fraction)


def test_an_empty_heldout_set_names_the_fraction(tiny_bank) -> None:
    with pytest.raises(ConfigError, match="data.heldout_fraction 0.0 holds out too few"):
        select_episodes(tiny_bank, split=HELDOUT_SPLIT, heldout_fraction=0.0)
