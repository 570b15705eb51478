"""Aggregate scores with bootstrap confidence intervals for the result tables.

Scores are ``(runs, episodes)`` arrays: one row per training seed, one column per evaluation
episode. The interquartile mean (IQM) and the percentile bootstrap follow rliable (Agarwal et
al. 2021, "Deep RL at the Edge of the Statistical Precipice"), reimplemented on numpy and
scipy: rliable 1.2.0 needs ``arch<8``, which does not import under pandas 3, and its
stratified bootstrap draws from numpy's global RNG whatever ``random_state`` it is given.
Statistics are of the pooled scores; for ``iqm`` and ``mean`` with ``scheme="stratified"``
the points and intervals equal rliable's given the same index draws (rliable's
``aggregate_median`` is instead the median of per-column means, a statistic of task suites).

Two policies evaluated on the same episodes (column j of both is one start and target) compare
with :func:`paired_difference`: a crossed bootstrap (Owen 2007, "The pigeonhole bootstrap") that
draws each policy's runs on their own and one set of episodes that both share, so an episode's
difficulty, common to both, cancels out of the difference instead of widening its interval;
``ratio_to_reference(..., paired=True)`` is the same bootstrap for a ratio of the two.

Two resampling schemes, vectorised over replicates:

- ``hierarchical`` (default): draw runs with replacement, then episodes with replacement
  within each drawn run. A seed's episodes share one policy, so this keeps the seed-to-seed
  variance; it is mildly conservative (within-run noise is counted twice, at most a sqrt(2)
  wider interval when seeds agree), and with a single run it is the plain episode bootstrap.
- ``stratified``: rliable's ``StratifiedBootstrap`` with episodes as its tasks: every episode
  column draws its own runs. Use it for parity with rliable; on our scores it divides the
  seed-to-seed variance by the number of episodes, so its intervals are too narrow whenever
  seeds differ.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import stats

Statistic = Literal["iqm", "mean", "median"]
Scheme = Literal["hierarchical", "stratified"]
# resampled scores per vectorised chunk of replicates: ~32 MB of float64
_CHUNK = 1 << 22


@dataclass(frozen=True)
class Interval:
    point: float  # the statistic of all scores
    low: float  # percentile bootstrap bounds
    high: float
    n_runs: int  # runs used, after dropping missing ones

    def text(self, signed: bool = False) -> str:
        """``1.47 [1.37, 1.59]``: the point and its bounds, two decimals, as the tables print;
        ``signed`` for differences: ``+0.13 [-0.02, +0.27]``."""
        f = "+.2f" if signed else ".2f"
        return f"{self.point:{f}} [{self.low:{f}}, {self.high:{f}}]"


def _iqm_rows(x: np.ndarray) -> np.ndarray:
    # scipy cuts floor(n / 4) scores from each end, as rliable's aggregate_iqm
    return stats.trim_mean(x, 0.25, axis=-1)


def _mean_rows(x: np.ndarray) -> np.ndarray:
    return x.mean(axis=-1)


def _median_rows(x: np.ndarray) -> np.ndarray:
    return np.median(x, axis=-1)


_STATISTICS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "iqm": _iqm_rows,
    "mean": _mean_rows,
    "median": _median_rows,
}


def _statistic(name: str) -> Callable[[np.ndarray], np.ndarray]:
    if name not in _STATISTICS:
        raise ValueError(f"statistic must be one of {sorted(_STATISTICS)}, got {name!r}")
    return _STATISTICS[name]


def _runs(scores: np.ndarray, name: str, allow_missing: bool) -> np.ndarray:
    """``scores`` as float64 (runs, episodes) without its missing (all-NaN) runs."""
    x = np.asarray(scores, dtype=np.float64)
    if x.ndim != 2 or x.size == 0:
        raise ValueError(f"{name} must be a non-empty (runs, episodes) array, got shape {x.shape}")
    missing = np.isnan(x).all(axis=1)
    if np.isinf(x).any() or np.isnan(x[~missing]).any():
        raise ValueError(f"{name} has non-finite scores inside a run; only whole runs may be NaN")
    if missing.all():
        raise ValueError(f"{name} has no run with scores")
    if missing.any() and not allow_missing:
        raise ValueError(
            f"{name} has {int(missing.sum())} missing runs (all-NaN rows); "
            "pass allow_missing=True to drop them"
        )
    return x[~missing]


def _check_bootstrap(reps: int, confidence: float, scheme: str) -> None:
    if reps < 1:
        raise ValueError(f"reps must be >= 1, got {reps}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if scheme not in ("hierarchical", "stratified"):
        raise ValueError(f"scheme must be 'hierarchical' or 'stratified', got {scheme!r}")


def _replicates(
    x: np.ndarray,
    statistic: Callable[[np.ndarray], np.ndarray],
    reps: int,
    rng: np.random.Generator,
    scheme: Scheme,
) -> np.ndarray:
    """The statistic of ``reps`` bootstrap resamples of ``x`` (runs, episodes) -> (reps,)."""
    runs, episodes = x.shape
    chunk = max(1, _CHUNK // x.size)
    out = np.empty(reps)
    for start in range(0, reps, chunk):
        k = min(chunk, reps - start)
        if scheme == "hierarchical":
            rows = rng.integers(runs, size=(k, runs, 1))
            cols = rng.integers(episodes, size=(k, runs, episodes))
        else:
            rows = rng.integers(runs, size=(k, runs, episodes))
            cols = np.arange(episodes)
        out[start : start + k] = statistic(x[rows, cols].reshape(k, -1))
    return out


def _crossed_replicates(
    x: np.ndarray,
    ref: np.ndarray,
    statistic: Callable[[np.ndarray], np.ndarray],
    reps: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """The statistic of ``reps`` crossed resamples of two (runs, episodes) arrays over the same
    episodes: each array's runs drawn on their own, one set of episode columns shared by every
    drawn run of both -> two (reps,) arrays."""
    if x.shape[1] != ref.shape[1]:
        raise ValueError(
            f"paired scores need the same episodes: scores have {x.shape[1]} episodes, "
            f"reference_scores {ref.shape[1]}"
        )
    episodes = x.shape[1]
    chunk = max(1, _CHUNK // (x.size + ref.size))
    ours, theirs = np.empty(reps), np.empty(reps)
    for start in range(0, reps, chunk):
        k = min(chunk, reps - start)
        cols = rng.integers(episodes, size=(k, 1, episodes))
        rows = rng.integers(x.shape[0], size=(k, x.shape[0], 1))
        ref_rows = rng.integers(ref.shape[0], size=(k, ref.shape[0], 1))
        ours[start : start + k] = statistic(x[rows, cols].reshape(k, -1))
        theirs[start : start + k] = statistic(ref[ref_rows, cols].reshape(k, -1))
    return ours, theirs


def _interval(point: float, replicates: np.ndarray, confidence: float, n_runs: int) -> Interval:
    tail = (1.0 - confidence) / 2
    low, high = np.quantile(replicates, [tail, 1.0 - tail])
    return Interval(point=float(point), low=float(low), high=float(high), n_runs=n_runs)


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean of all scores (runs, episodes): the mean of the middle 50%."""
    return float(_iqm_rows(_runs(scores, "scores", allow_missing=False).ravel()))


def interval_estimate(
    scores: np.ndarray,
    statistic: Statistic = "iqm",
    reps: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
    *,
    scheme: Scheme = "hierarchical",
    allow_missing: bool = False,
) -> Interval:
    """``statistic`` of the pooled scores (runs, episodes) with a percentile bootstrap interval.

    ``allow_missing`` drops all-NaN runs instead of raising; ``n_runs`` reports those kept.
    """
    _check_bootstrap(reps, confidence, scheme)
    fn = _statistic(statistic)
    x = _runs(scores, "scores", allow_missing)
    replicates = _replicates(x, fn, reps, np.random.default_rng(seed), scheme)
    return _interval(fn(x.ravel()), replicates, confidence, x.shape[0])


def ratio_to_reference(
    scores: np.ndarray,
    reference_scores: np.ndarray,
    statistic: Statistic = "mean",
    reps: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
    *,
    scheme: Scheme = "hierarchical",
    allow_missing: bool = False,
    paired: bool = False,
) -> Interval:
    """Ratio statistic(scores) / statistic(reference_scores), e.g. to the Expert, with a CI.

    By default the two score sets are resampled independently and the interval is the
    percentile interval of the replicate ratios. ``paired`` is for two policies evaluated on the
    same episodes (column j of both is one episode): the crossed bootstrap of
    :func:`paired_difference`, so the interval leaves out the episodes' shared difficulty.
    ``n_runs`` counts the runs of ``scores``.
    """
    _check_bootstrap(reps, confidence, scheme)
    if paired and scheme != "hierarchical":
        raise ValueError(
            "a paired ratio resamples runs, then shared episodes: scheme must be "
            f"'hierarchical', got {scheme!r}"
        )
    fn = _statistic(statistic)
    x = _runs(scores, "scores", allow_missing)
    ref = _runs(reference_scores, "reference_scores", allow_missing)
    ref_point = fn(ref.ravel())
    if ref_point <= 0:
        raise ValueError(f"reference_scores must have a positive {statistic}, got {ref_point}")
    if paired:
        numerator, denominator = _crossed_replicates(x, ref, fn, reps, np.random.default_rng(seed))
    else:
        rng_scores, rng_ref = np.random.default_rng(seed).spawn(2)
        numerator = _replicates(x, fn, reps, rng_scores, scheme)
        denominator = _replicates(ref, fn, reps, rng_ref, scheme)
    return _interval(fn(x.ravel()) / ref_point, numerator / denominator, confidence, x.shape[0])


def paired_difference(
    scores: np.ndarray,
    reference_scores: np.ndarray,
    statistic: Statistic = "mean",
    reps: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
    *,
    allow_missing: bool = False,
) -> Interval:
    """statistic(scores) - statistic(reference_scores) over the same episodes, with a CI.

    Both are (runs, episodes) arrays whose column j is the same episode. Each replicate draws
    the runs of each with replacement (they are different fits) and one set of episode columns
    that every drawn run of both shares. ``n_runs`` counts the runs of ``scores``.
    """
    _check_bootstrap(reps, confidence, "hierarchical")
    fn = _statistic(statistic)
    x = _runs(scores, "scores", allow_missing)
    ref = _runs(reference_scores, "reference_scores", allow_missing)
    ours, theirs = _crossed_replicates(x, ref, fn, reps, np.random.default_rng(seed))
    return _interval(fn(x.ravel()) - fn(ref.ravel()), ours - theirs, confidence, x.shape[0])
