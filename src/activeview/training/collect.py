"""The offline buffer (Algorithm 1, stage 1): a behaviour policy's rollouts, cached on disk.

A cache file is named by a hash of everything the rollouts depend on (dataset, policy, number of
episodes, seed, horizon, episode pool), so a hit is exactly what a fresh collection would give.
Files are written to a temporary name and renamed, so an interrupted run never leaves a partial
cache; a file that is corrupt nonetheless is reported (delete it to collect again).
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from activeview.data.bank import SceneBank
from activeview.data.storage import DatasetError
from activeview.envs.batched import BatchedEnv
from activeview.evaluation.evaluate import sample_episodes
from activeview.evaluation.rollout import rollout
from activeview.policies import make_policy
from activeview.policies.noisy import NoisyPolicy
from activeview.training.buffer import Trajectories
from activeview.utils.config import stable_hash

logger = logging.getLogger(__name__)


def cache_path(
    cache_dir: Path,
    dataset_key: str,
    policy_name: str,
    pool: np.ndarray,
    n: int,
    horizon: int,
    seed: int,
    noise: float = 0.0,
) -> Path:
    """``<cache_dir>/<policy>-<hash>.npz`` for a sorted episode pool."""
    pool_hash = hashlib.sha256(pool.astype(np.int64).tobytes()).hexdigest()[:16]
    identity = {
        "dataset": dataset_key,
        "policy": policy_name,
        "n": n,
        "seed": seed,
        "horizon": horizon,
        "episodes": pool_hash,
    }
    # Only noisy collections name their noise, so the caches of noiseless ones keep their names.
    key = stable_hash(identity | ({"noise": noise} if noise else {}))
    return Path(cache_dir) / f"{policy_name}-{key}.npz"


def collect_trajectories(
    bank: SceneBank,
    policy_name: str,
    episode_ids: np.ndarray,
    n: int,
    horizon: int,
    seed: int,
    cache_dir: Path | None,
    dataset_key: str,
    noise: float = 0.0,
) -> Trajectories:
    """``n`` rollouts of ``make_policy(policy_name)`` from episodes of ``episode_ids``.

    Episodes are chosen by :func:`sample_episodes` (repeating when ``n`` exceeds the pool) and
    rolled out for ``horizon`` steps; selection and policy draw from seeds spawned from ``seed``.
    ``noise`` > 0 makes the policy a :class:`NoisyPolicy` with that largest epsilon.
    With ``cache_dir`` the result is loaded from, or else saved to, its cache file.
    """
    pool = np.sort(np.asarray(episode_ids, dtype=np.int64))  # the pool's order must not matter
    path = None
    if cache_dir is not None:
        path = cache_path(Path(cache_dir), dataset_key, policy_name, pool, n, horizon, seed, noise)
        if path.is_file():
            trajectories = _load(path, n, horizon)
            logger.info("loaded %d %s trajectories from %s", n, policy_name, path)
            return trajectories
    policy = make_policy(policy_name)
    if noise:
        policy = NoisyPolicy(policy, noise)
    selection_seed, policy_seed = np.random.SeedSequence(seed).spawn(2)
    ids = sample_episodes(pool, n, selection_seed)
    env = BatchedEnv(bank, horizon=horizon, images=False)
    trajectories = Trajectories.from_rollout(rollout(policy, env, ids, policy_seed), bank)
    logger.info(
        "collected %d %s trajectories (mean return %.3f)",
        n,
        policy_name,
        trajectories.returns.mean(),
    )
    if path is not None:
        _save(path, trajectories)
    return trajectories


def _save(path: Path, trajectories: Trajectories) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    # A unique temporary name per writer: concurrent ranks each rename a complete file.
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f"{path.name}.", suffix=".tmp")
    tmp = Path(name)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **trajectories.to_arrays())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _load(path: Path, n: int, horizon: int) -> Trajectories:
    try:
        with np.load(path, allow_pickle=False) as arrays:
            trajectories = Trajectories.from_arrays({name: arrays[name] for name in arrays.files})
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:
        raise DatasetError(
            f"{path} is a corrupt trajectory cache ({error}): delete it to collect again"
        ) from None
    if len(trajectories) != n or trajectories.horizon != horizon:
        raise DatasetError(
            f"{path} holds {len(trajectories)} trajectories of {trajectories.horizon} steps, "
            f"expected {n} of {horizon}: delete it to collect again"
        )
    return trajectories
