"""Evaluate a policy on sampled episodes of a split of a scene bank, and print the report."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from activeview.data.bank import SceneBank
from activeview.envs.batched import DEFAULT_HORIZON, DEFAULT_MAX_DEPTH, BatchedEnv
from activeview.envs.episodes import DEFAULT_HELDOUT_FRACTION, HELDOUT_SPLIT, select_episodes
from activeview.evaluation.report import EvaluationReport, summarize
from activeview.evaluation.rollout import rollout
from activeview.policies import make_policy
from activeview.policies.base import Policy, Seed
from activeview.utils.errors import ConfigError

logger = logging.getLogger(__name__)


def sample_episodes(pool: np.ndarray, n: int, seed: Seed) -> np.ndarray:
    """The first ``n`` of a seeded permutation of ``pool``, cycling through it again when
    ``n`` exceeds its size (then episodes repeat, which is logged)."""
    if n < 1:
        raise ConfigError(f"the number of episodes must be at least 1, got {n}")
    if n > pool.size:
        logger.warning(
            "%d episodes requested but only %d exist: episodes repeat (each up to %d times)",
            n,
            pool.size,
            -(-n // pool.size),
        )
    return np.resize(np.random.default_rng(seed).permutation(pool), n)


def evaluation_episodes(
    pool: np.ndarray, episodes: int, seed: int
) -> tuple[np.ndarray, np.random.SeedSequence]:
    """The ``episodes`` ids of ``pool`` an evaluation seeded ``seed`` rolls out, and the seed
    of its policy's draws: the same episodes for every policy given the same seed."""
    selection_seed, policy_seed = np.random.SeedSequence(seed).spawn(2)
    return sample_episodes(pool, episodes, selection_seed), policy_seed


def evaluate(
    bank: SceneBank,
    policy_name: str,
    split: str,
    episodes: int,
    seed: int,
    horizon: int = DEFAULT_HORIZON,
    heldout_fraction: float = DEFAULT_HELDOUT_FRACTION,
) -> EvaluationReport:
    """:func:`evaluate_policy` of the reference policy ``make_policy(policy_name)``."""
    return evaluate_policy(
        bank,
        make_policy(policy_name),
        policy_name,
        split,
        episodes,
        seed,
        horizon,
        heldout_fraction=heldout_fraction,
    )


def evaluate_policy(
    bank: SceneBank,
    policy: Policy,
    name: str,
    split: str,
    episodes: int,
    seed: int,
    horizon: int = DEFAULT_HORIZON,
    images: bool = False,
    max_depth: float = DEFAULT_MAX_DEPTH,
    heldout_fraction: float = DEFAULT_HELDOUT_FRACTION,
) -> EvaluationReport:
    """Roll ``policy`` out on ``episodes`` episodes of ``split`` (all the bank's categories,
    chosen by :func:`sample_episodes`) and return :func:`summarize`'s report with the episode
    pool size and seed added. ``images`` feeds RGB and depth (learned policies need them);
    ``heldout_fraction`` splits the training plans' starts into ``train`` and
    ``train-heldout``."""
    pool = select_episodes(bank, split=split, heldout_fraction=heldout_fraction)
    ids, policy_seed = evaluation_episodes(pool, episodes, seed)
    env = BatchedEnv(bank, horizon=horizon, max_depth=max_depth, images=images)
    report = summarize(bank, rollout(policy, env, ids, policy_seed), name, split)
    held = heldout_fraction if split in ("train", HELDOUT_SPLIT) else None
    return dataclasses.replace(
        report, seed=seed, episodes_available=int(pool.size), heldout_fraction=held
    )


def format_table(report: EvaluationReport) -> str:
    """A plain-text table of a report: one row per category, then the overall row."""
    header = f"{'category':<12} {'episodes':>8} {'reward':>13} {'recall':>7} {'precision':>9} "
    header += f"{'failure':>7}"
    title = f"policy {report.policy}, split {report.split}, horizon {report.horizon}"
    if report.transfer:
        title += f", transfer test from world {report.transfer['checkpoint_world']['world_hash']}"
    rows = [title, header]
    for name, m in [*report.categories.items(), ("overall", report.overall)]:
        reward = f"{m.reward_mean:.2f} ± {m.reward_std:.2f}"
        rows.append(
            f"{name:<12} {m.episodes:>8} {reward:>13} {m.recall:>7.3f} "
            f"{m.precision:>9.3f} {m.failure_rate:>7.3f}"
        )
    return "\n".join(rows)
