"""Replicate statistics against values worked by hand and against independent computations."""

from __future__ import annotations

import math
from collections import Counter
from fractions import Fraction
from itertools import combinations, product

import numpy as np
import pytest
from percentile_bootstrap import scipy_interval
from scipy import stats

from worker import replicates
from worker.replicates import (
    best_index,
    best_so_far,
    bootstrap_difference,
    bootstrap_differences,
    describe,
    mann_whitney_p,
)


def test_describe_fixed_numbers() -> None:
    # 2, 4, 4, 4, 5, 5, 7, 9: mean 40/8 = 5; squared deviations 9+1+1+1+0+0+4+16 = 32, so the
    # sample variance is 32/7 and sd = sqrt(32/7) = 2.138...; median (4 + 5)/2 = 4.5.
    described = describe([2, 4, 4, 4, 5, 5, 7, 9])
    assert described.mean == 5.0
    assert described.sd == pytest.approx(math.sqrt(32 / 7), rel=1e-15)
    assert described.median == 4.5
    assert (described.min, described.max) == (2.0, 9.0)


def test_describe_odd_count_median_and_two_values() -> None:
    assert describe([3.0, 1.0, 2.0]).median == 2.0
    # 10 and 20: mean 15, deviations ±5, variance 50/1, sd sqrt(50)
    two = describe([10.0, 20.0])
    assert (two.mean, two.median) == (15.0, 15.0)
    assert two.sd == pytest.approx(math.sqrt(50.0), rel=1e-15)


def test_describe_small_samples() -> None:
    one = describe([42.0])
    assert (one.mean, one.sd, one.median, one.min, one.max) == (42.0, None, 42.0, 42.0, 42.0)
    empty = describe([])
    assert (empty.mean, empty.sd, empty.median, empty.min, empty.max) == (None,) * 5


def test_describe_refuses_nan_and_matrices() -> None:
    with pytest.raises(ValueError, match="NaN"):
        describe([1.0, float("nan")])
    with pytest.raises(ValueError, match="1-D"):
        describe([[1.0, 2.0]])


def exact_two_sided_p(a: list[float], b: list[float]) -> float:
    """The exact two-sided Mann–Whitney p by enumerating every split of the pooled (tie-free)
    values into groups of len(a) and len(b): 2 × the smaller tail of U, at most 1."""
    pooled = a + b
    u_observed = sum(x > y for x in a for y in b)
    us = []
    for chosen in combinations(range(len(pooled)), len(a)):
        first = [pooled[i] for i in chosen]
        second = [pooled[i] for i in range(len(pooled)) if i not in chosen]
        us.append(sum(x > y for x in first for y in second))
    below = sum(u <= u_observed for u in us) / len(us)
    above = sum(u >= u_observed for u in us) / len(us)
    return min(1.0, 2 * min(below, above))


@pytest.mark.parametrize(
    ("a", "b", "p"),
    [
        # n = 2 + 2: C(4, 2) = 6 equally likely splits. Every b above every a: U = 0, and only
        # one split of six has U = 0, so P(U <= 0) = 1/6 and p = 2/6.
        ([1.0, 2.0], [3.0, 4.0], 2 / 6),
        # One pair in a's favour (3 > 2): U = 1. U over the six splits: 0, 1, 2, 2, 3, 4, so
        # P(U <= 1) = 2/6 and p = 4/6.
        ([1.0, 3.0], [2.0, 4.0], 4 / 6),
        # n = 3 + 2: C(5, 2) = 10 splits; U = 1 (4 > 3). U counts: 0:1, 1:1, 2:2, 3:2, 4:2,
        # 5:1, 6:1, so P(U <= 1) = 2/10 and p = 0.4.
        ([1.0, 2.0, 4.0], [3.0, 5.0], 0.4),
        # 3 + 3, all of a above b: U = 9, P(U >= 9) = 1/C(6, 3) = 1/20, p = 0.1.
        ([4.0, 5.0, 6.0], [1.0, 2.0, 3.0], 0.1),
    ],
)
def test_mann_whitney_worked_by_hand(a: list[float], b: list[float], p: float) -> None:
    found = mann_whitney_p(a, b)
    assert found == pytest.approx(p, rel=1e-12)
    assert found == pytest.approx(exact_two_sided_p(a, b), rel=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mann_whitney_equals_scipy(seed: int) -> None:
    rng = np.random.default_rng(seed)
    a = np.round(rng.normal(60.0, 10.0, size=7), 1)  # ties possible after rounding
    b = np.round(rng.normal(65.0, 10.0, size=12), 1)
    expected = stats.mannwhitneyu(a, b, alternative="two-sided")
    assert mann_whitney_p(a, b) == float(expected.pvalue)


def test_mann_whitney_with_ties_and_identical_samples() -> None:
    tied_a, tied_b = [50.0, 50.0, 75.0], [50.0, 100.0, 100.0]
    expected = stats.mannwhitneyu(tied_a, tied_b, alternative="two-sided")
    assert mann_whitney_p(tied_a, tied_b) == float(expected.pvalue)
    assert mann_whitney_p([100.0, 100.0], [100.0, 100.0, 100.0]) == 1.0


def test_empty_samples_are_refused() -> None:
    with pytest.raises(ValueError, match="at least one"):
        mann_whitney_p([], [1.0])
    with pytest.raises(ValueError, match="at least one"):
        bootstrap_difference([1.0], [], resamples=10, seed=0)


#: Two irregular samples (few equal resample means) and a pair of the summary's sizes.
SAMPLES = [
    ([62.51, 68.77, 75.03, 56.29, 81.2, 70.4], [50.06, 56.21, 62.57, 43.7, 51.9]),
    ([87.5, 75.0, 93.75], [62.5, 75.0, 50.0]),
]


@pytest.mark.parametrize(("a", "b"), SAMPLES)
@pytest.mark.parametrize(
    ("resamples", "seed", "confidence"), [(10_000, 0, 0.95), (2000, 11, 0.95), (3000, 3, 0.5)]
)
def test_bootstrap_equals_scipy(
    a: list[float], b: list[float], resamples: int, seed: int, confidence: float
) -> None:
    """The interval is SciPy's percentile bootstrap drawn from the same generator: the same
    resamples, the same quantiles (the summary's 10,000 resamples, seed 0, 95 % among them)."""
    result = bootstrap_difference(a, b, resamples=resamples, seed=seed, confidence=confidence)
    assert result.difference == pytest.approx(np.mean(a) - np.mean(b), rel=1e-15)
    low, high = scipy_interval(a, b, resamples=resamples, seed=seed, confidence=confidence)
    assert result.ci_low == pytest.approx(low, abs=1e-9)
    assert result.ci_high == pytest.approx(high, abs=1e-9)
    assert result.ci_low < result.difference < result.ci_high


def exact_quantiles(a: list[float], b: list[float], levels: list[float]) -> list[Fraction]:
    """The ``levels`` quantiles of the exact bootstrap distribution of mean(a*) − mean(b*),
    by enumerating every resample of each sample (n^n · m^m equally likely pairs): the smallest
    difference whose cumulative probability reaches the level."""
    counts: Counter[Fraction] = Counter()
    for ra in product(a, repeat=len(a)):
        for rb in product(b, repeat=len(b)):
            mean_a = sum(map(Fraction, ra)) / len(a)
            counts[mean_a - sum(map(Fraction, rb)) / len(b)] += 1
    total = sum(counts.values())
    found = []
    for level in levels:
        cumulative = 0
        for difference in sorted(counts):
            cumulative += counts[difference]
            if cumulative / total >= level:
                found.append(difference)
                break
    return found


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("confidence", [0.95, 0.6])
def test_bootstrap_from_first_principles(seed: int, confidence: float) -> None:
    """Resampling 3 and 2 values, the differences of means take 15 values with known
    probabilities (1/108 each pair); each end of the interval lies where the cumulative
    probability passes (1 ∓ confidence)/2 away from a step, so 10,000 resamples find it."""
    a, b = [0.0, 1.0, 3.0], [0.0, 2.0]
    tail = (1 - confidence) / 2
    low, high = exact_quantiles(a, b, [tail, 1 - tail])
    assert (low, high) == ((Fraction(-5, 3), Fraction(7, 3)) if confidence == 0.95 else
                           (Fraction(-2, 3), Fraction(4, 3)))  # fmt: skip
    result = bootstrap_difference(a, b, resamples=10_000, seed=seed, confidence=confidence)
    assert result.ci_low == pytest.approx(float(low), abs=1e-12)
    assert result.ci_high == pytest.approx(float(high), abs=1e-12)


def test_bootstrap_is_reproducible() -> None:
    a, b = SAMPLES[0]
    result = bootstrap_difference(a, b, resamples=2000, seed=11)
    assert bootstrap_difference(a, b, resamples=2000, seed=11) == result
    assert bootstrap_difference(a, b, resamples=2000, seed=12) != result


def test_bootstrap_confidence_widens_the_interval() -> None:
    a, b = [1.0, 2.0, 3.0, 4.0], [2.0, 2.5, 3.5]
    narrow = bootstrap_difference(a, b, resamples=4000, seed=3, confidence=0.5)
    wide = bootstrap_difference(a, b, resamples=4000, seed=3, confidence=0.99)
    assert wide.ci_low < narrow.ci_low < narrow.ci_high < wide.ci_high


def test_bootstrap_of_single_values_is_the_difference() -> None:
    result = bootstrap_difference([70.0], [60.0], resamples=50, seed=0)
    assert (result.difference, result.ci_low, result.ci_high) == (10.0, 10.0, 10.0)


@pytest.mark.parametrize("bad", [{"resamples": 0}, {"confidence": 1.0}, {"confidence": 0.0}])
def test_bootstrap_refuses_bad_settings(bad: dict[str, float]) -> None:
    options = {"resamples": 10, "seed": 0, "confidence": 0.95, **bad}
    with pytest.raises(ValueError):
        bootstrap_difference([1.0], [2.0], **options)  # type: ignore[arg-type]


def test_best_index_follows_the_criterion() -> None:
    success = [50.0, 75.0, 75.0, 25.0]
    recovery = [2.0, 4.0, 3.0, 1.0]
    assert best_index(success, recovery, criterion="success_rate") == 2  # tie on 75: lower rec.
    assert best_index(success, recovery, criterion="recovery_time") == 3
    assert best_index([75.0, 75.0], [3.0, 3.0], criterion="success_rate") == 0  # first of equals


def test_best_so_far_keeps_the_incumbent() -> None:
    success, recovery = best_so_far(
        [50.0, 40.0, 75.0, 75.0], [3.0, 1.0, 4.0, 2.0], criterion="success_rate"
    )
    assert success.tolist() == [50.0, 50.0, 75.0, 75.0]
    assert recovery.tolist() == [3.0, 3.0, 4.0, 2.0]
    success, recovery = best_so_far([50.0, 40.0, 75.0], [3.0, 1.0, 4.0], criterion="recovery_time")
    assert (success.tolist(), recovery.tolist()) == ([50.0, 40.0, 40.0], [3.0, 1.0, 1.0])


def test_several_figures_share_one_draw_and_equal_each_alone() -> None:
    rng = np.random.default_rng(4)
    success, recovery = rng.normal(60, 10, size=(2, 5))
    ref_success, ref_recovery = rng.normal(55, 10, size=(2, 7))
    both = bootstrap_differences(
        [success, recovery], [ref_success, ref_recovery], resamples=3000, seed=9
    )
    alone = [
        bootstrap_difference(success, ref_success, resamples=3000, seed=9),
        bootstrap_difference(recovery, ref_recovery, resamples=3000, seed=9),
    ]
    assert both == alone
    with pytest.raises(ValueError, match="figures"):
        bootstrap_differences([success], [ref_success, ref_recovery], resamples=10, seed=0)


def test_drawing_in_chunks_is_the_same_stream(monkeypatch: pytest.MonkeyPatch) -> None:
    """Large samples draw their indices a chunk at a time: the interval is the one drawn in
    one go (SciPy's)."""
    a = np.random.default_rng(5).normal(0.0, 1.0, size=13)
    b = np.random.default_rng(6).normal(0.5, 1.0, size=11)
    whole = bootstrap_difference(a, b, resamples=1000, seed=2)
    monkeypatch.setattr(replicates, "BOOTSTRAP_CHUNK", 50)  # 3 or 4 resamples a chunk
    chunked = bootstrap_difference(a, b, resamples=1000, seed=2)
    assert chunked == whole
    low, high = scipy_interval(a, b, resamples=1000, seed=2)
    assert (chunked.ci_low, chunked.ci_high) == pytest.approx((low, high), abs=1e-12)
