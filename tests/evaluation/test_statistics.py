"""IQM and bootstrap intervals for the result tables."""

from __future__ import annotations

import numpy as np
import pytest

from activeview.evaluation.statistics import (
    Interval,
    interval_estimate,
    iqm,
    paired_difference,
    ratio_to_reference,
)


def normal_scores(runs: int, episodes: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(5.0, 2.0, size=(runs, episodes))


def width(interval: Interval) -> float:
    return interval.high - interval.low


def test_iqm_is_the_mean_of_the_middle_half() -> None:
    # 1..8: the middle half is 3..6
    assert iqm(np.arange(1.0, 9.0).reshape(2, 4)) == pytest.approx(4.5)
    # 1..10: floor(10 / 4) = 2 cut from each end leaves 3..8 (rliable's convention)
    assert iqm(np.arange(1.0, 11.0).reshape(5, 2)) == pytest.approx(5.5)
    # robust to an outlier run, unlike the mean
    assert iqm(np.array([[1.0, 2.0, 3.0, 1000.0]])) == pytest.approx(2.5)


@pytest.mark.parametrize(
    ("statistic", "expected"),
    [("iqm", 4.5), ("mean", 4.5), ("median", 4.5)],
)
def test_point_is_the_statistic_of_the_pooled_scores(statistic: str, expected: float) -> None:
    scores = np.arange(1.0, 9.0).reshape(2, 4)
    result = interval_estimate(scores, statistic, reps=200)
    assert result.point == pytest.approx(expected)
    assert result.low <= result.point <= result.high
    assert result.n_runs == 2


@pytest.mark.parametrize("scheme", ["hierarchical", "stratified"])
def test_interval_contains_the_point_and_shrinks_with_more_data(scheme: str) -> None:
    small = interval_estimate(normal_scores(5, 20), scheme=scheme)
    large = interval_estimate(normal_scores(5, 500), scheme=scheme)
    for result in (small, large):
        assert result.low < result.point < result.high
    assert width(large) < width(small) / 3  # ~sqrt(25) narrower


@pytest.mark.parametrize(
    ("scheme", "shape"), [("hierarchical", (1, 400)), ("stratified", (400, 1))]
)
def test_without_structure_both_schemes_are_the_iid_bootstrap(
    scheme: str, shape: tuple[int, int]
) -> None:
    # the 95% interval of a mean of n normal scores is about 2 * 1.96 sigma / sqrt(n)
    scores = normal_scores(*shape)
    result = interval_estimate(scores, "mean", reps=4000, scheme=scheme)
    expected = 2 * 1.96 * scores.std() / np.sqrt(scores.size)
    assert width(result) == pytest.approx(expected, rel=0.1)
    assert result.point == pytest.approx(scores.mean())


def test_hierarchical_keeps_the_seed_to_seed_variance_that_stratified_loses() -> None:
    # one policy per seed: every episode of run r is offset by r
    offsets = np.arange(5.0)[:, None]
    scores = offsets + np.random.default_rng(0).normal(0.0, 0.1, size=(5, 50))
    hierarchical = interval_estimate(scores, "mean", scheme="hierarchical")
    stratified = interval_estimate(scores, "mean", scheme="stratified")
    # the standard error of the mean of the five run means is ~ std(offsets) / sqrt(5)
    assert width(hierarchical) == pytest.approx(2 * 1.96 * offsets.std() / np.sqrt(5), rel=0.25)
    assert width(hierarchical) > 3 * width(stratified)


def test_constant_scores_give_a_degenerate_interval() -> None:
    assert interval_estimate(np.full((3, 4), 2.0)) == Interval(2.0, 2.0, 2.0, n_runs=3)


def test_seeded_determinism() -> None:
    scores = normal_scores(4, 30)
    assert interval_estimate(scores, seed=7) == interval_estimate(scores, seed=7)
    assert interval_estimate(scores, seed=7) != interval_estimate(scores, seed=8)


def test_higher_confidence_gives_a_wider_interval() -> None:
    scores = normal_scores(4, 30)
    assert width(interval_estimate(scores, confidence=0.99)) > width(
        interval_estimate(scores, confidence=0.8)
    )


def test_missing_runs_raise_unless_allowed_and_are_then_dropped() -> None:
    scores = normal_scores(4, 10)
    scores[2] = np.nan
    with pytest.raises(ValueError, match="1 missing runs.*allow_missing=True"):
        interval_estimate(scores)
    with pytest.raises(ValueError, match="missing runs"):
        iqm(scores)
    dropped = interval_estimate(scores, allow_missing=True)
    assert dropped.n_runs == 3
    assert dropped == interval_estimate(np.delete(scores, 2, axis=0))


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_scores_inside_a_run_always_raise(bad: float) -> None:
    scores = normal_scores(3, 5)
    scores[1, 2] = bad
    with pytest.raises(ValueError, match="inside a run"):
        interval_estimate(scores, allow_missing=True)


def test_all_runs_missing_raises() -> None:
    with pytest.raises(ValueError, match="no run"):
        interval_estimate(np.full((2, 3), np.nan), allow_missing=True)


def test_ratio_to_reference() -> None:
    policy = normal_scores(5, 40, seed=1) + 1.0
    expert = normal_scores(5, 40, seed=2)
    result = ratio_to_reference(policy, expert)
    assert result.point == pytest.approx(policy.mean() / expert.mean())
    assert result.low < result.point < result.high
    assert result == ratio_to_reference(policy, expert)
    assert ratio_to_reference(np.full((2, 3), 3.0), np.full((4, 3), 2.0)) == Interval(
        1.5, 1.5, 1.5, n_runs=2
    )


def test_ratio_to_reference_drops_missing_runs_of_both() -> None:
    policy, expert = normal_scores(3, 10, seed=1), normal_scores(3, 10, seed=2)
    expert[0] = np.nan
    with pytest.raises(ValueError, match="reference_scores has 1 missing runs"):
        ratio_to_reference(policy, expert)
    assert ratio_to_reference(policy, expert, allow_missing=True).point == pytest.approx(
        policy.mean() / expert[1:].mean()
    )


def shared_difficulty(runs: int, episodes: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Two policies on the same episodes, whose difficulty (sd 3) dwarfs each policy's own noise
    (sd 0.2); the first is better by 0.3 on average."""
    rng = np.random.default_rng(seed)
    difficulty = rng.normal(10.0, 3.0, size=episodes)
    better = difficulty + 0.3 + rng.normal(0.0, 0.2, size=(runs, episodes))
    worse = difficulty + rng.normal(0.0, 0.2, size=(runs, episodes))
    return better, worse


def test_paired_difference_cancels_the_shared_episode_difficulty() -> None:
    better, worse = shared_difficulty(3, 60, seed=0)
    paired = paired_difference(better, worse)
    assert paired.point == pytest.approx(better.mean() - worse.mean())
    assert 0.0 < paired.low < 0.3 < paired.high
    unpaired = ratio_to_reference(better, worse)
    assert unpaired.low < 1.0  # independent resampling cannot tell them apart
    assert width(paired) < 0.2 * width(unpaired) * worse.mean()
    assert paired == paired_difference(better, worse)


def test_paired_difference_of_a_constant_shift_is_exact() -> None:
    scores = normal_scores(1, 50)
    shift = paired_difference(scores + 0.25, scores)
    assert (shift.point, shift.low, shift.high) == pytest.approx((0.25, 0.25, 0.25))
    same = paired_difference(scores, scores)
    assert (same.point, same.low, same.high) == pytest.approx((0.0, 0.0, 0.0))


def test_paired_difference_keeps_the_seed_to_seed_variance() -> None:
    better, worse = shared_difficulty(3, 60, seed=0)
    spread = better + np.array([[-0.3], [0.0], [0.3]])  # the same mean, seeds far apart
    assert width(paired_difference(spread, worse)) > 2 * width(paired_difference(better, worse))


def test_paired_difference_needs_the_same_episodes() -> None:
    with pytest.raises(ValueError, match="scores have 3 episodes, reference_scores 4"):
        paired_difference(normal_scores(2, 3), normal_scores(2, 4))


def test_paired_ratio_cancels_the_shared_episode_difficulty() -> None:
    better, worse = shared_difficulty(3, 60, seed=0)
    paired = ratio_to_reference(better, worse, paired=True)
    unpaired = ratio_to_reference(better, worse)
    assert paired.point == unpaired.point == pytest.approx(better.mean() / worse.mean())
    assert 1.0 < paired.low < paired.point < paired.high
    assert unpaired.low < 1.0
    assert width(paired) < 0.2 * width(unpaired)
    assert paired == ratio_to_reference(better, worse, paired=True)


def test_paired_ratio_of_a_constant_factor_is_exact_and_keeps_seed_spread() -> None:
    scores = np.abs(normal_scores(1, 50)) + 1.0
    double = ratio_to_reference(2.0 * scores, scores, paired=True)
    assert (double.point, double.low, double.high) == pytest.approx((2.0, 2.0, 2.0))
    seeds = 2.0 * scores * np.array([[0.8], [1.0], [1.2]])  # the same mean, seeds far apart
    spread = ratio_to_reference(seeds, scores, paired=True)
    assert spread.low < 1.9 and spread.high > 2.1


def test_paired_ratio_needs_the_same_episodes_and_the_hierarchical_scheme() -> None:
    with pytest.raises(ValueError, match="scores have 3 episodes, reference_scores 4"):
        ratio_to_reference(normal_scores(2, 3), normal_scores(2, 4), paired=True)
    with pytest.raises(ValueError, match="scheme must be 'hierarchical', got 'stratified'"):
        ratio_to_reference(
            normal_scores(2, 3), normal_scores(2, 3), scheme="stratified", paired=True
        )


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"statistic": "max"}, "statistic"),
        ({"scheme": "episodes"}, "scheme"),
        ({"confidence": 1.0}, "confidence"),
        ({"reps": 0}, "reps"),
    ],
)
def test_bad_arguments_raise(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        interval_estimate(normal_scores(2, 3), **kwargs)


def test_bad_shapes_and_references_raise() -> None:
    with pytest.raises(ValueError, match=r"\(runs, episodes\)"):
        interval_estimate(np.arange(5.0))
    with pytest.raises(ValueError, match="positive mean"):
        ratio_to_reference(normal_scores(2, 3), np.zeros((2, 3)))
