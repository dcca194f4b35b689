"""Statistics over replicate runs: a sample's description, the difference of two samples' means
with a bootstrap confidence interval, a two-sided Mann–Whitney U test, a run's best-so-far
curve, and what a study's figures draw of its groups (:class:`GroupRuns`).

Every function is pure and takes 1-D float arrays (a list converts); a sample is the figures of
a group's runs, one per replicate (success rates in %, recoveries in the runs' unit). SciPy is
imported inside :func:`mann_whitney_p`: importing this module does not load it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from worker.described import Described
from worker.fitness import Criterion
from worker.operators import rank
from worker.results import GenerationStats


@dataclass(frozen=True)
class Difference:
    """mean(values) − mean(reference) and its percentile bootstrap interval at ``confidence``."""

    difference: float
    ci_low: float
    ci_high: float


def sample(values: Any) -> np.ndarray:
    """``values`` as a 1-D float64 array; ValueError for another shape or a NaN."""
    array = np.asarray(values, dtype=np.float64)
    if array.ndim != 1:
        raise ValueError(f"a sample is 1-D, got shape {array.shape}")
    if np.isnan(array).any():
        raise ValueError("a sample must not contain NaN")
    return array


def describe(values: Any) -> Described:
    """Mean, sd (ddof = 1), median, min and max of ``values`` (n,)."""
    array = sample(values)
    n = len(array)
    if n == 0:
        return Described(mean=None, sd=None, median=None, min=None, max=None)
    return Described(
        mean=float(np.mean(array)),
        sd=float(np.std(array, ddof=1)) if n >= 2 else None,
        median=float(np.median(array)),
        min=float(np.min(array)),
        max=float(np.max(array)),
    )


#: How many indices a bootstrap draws at a time (its memory: 8 bytes each, and as many values).
BOOTSTRAP_CHUNK = 1 << 20


def bootstrap_difference(
    values: Any, reference: Any, *, resamples: int, seed: int, confidence: float = 0.95
) -> Difference:
    """The difference of means mean(values) − mean(reference) and its percentile bootstrap
    interval: ``resamples`` times, each sample is redrawn with replacement at its own size and
    the difference of the redrawn means taken; the interval is the (1 − confidence)/2 and
    (1 + confidence)/2 quantiles of those differences (NumPy's linear interpolation).

    Draws: ``numpy.random.default_rng(seed)`` first draws every resample of ``values`` (indices,
    shape (resamples, n), row by row), then every resample of ``reference`` (resamples,
    n_reference), so the interval is a function of the two samples and ``seed``. ValueError for
    an empty sample, resamples < 1 or a confidence outside (0, 1).
    """
    (found,) = bootstrap_differences(
        [values], [reference], resamples=resamples, seed=seed, confidence=confidence
    )
    return found


def bootstrap_differences(
    values: Sequence[Any],
    references: Sequence[Any],
    *,
    resamples: int,
    seed: int,
    confidence: float = 0.95,
) -> list[Difference]:
    """:func:`bootstrap_difference` of each pair ``values[k]``, ``references[k]``: several
    figures of the same two groups of runs (each ``values[k]`` of one length n, each
    ``references[k]`` of one length n_reference). One draw of the resample indices serves
    every pair, so each result equals :func:`bootstrap_difference` of its pair with ``seed``,
    at the cost of one. The indices are drawn :data:`BOOTSTRAP_CHUNK` at a time (the same
    stream as one draw), so memory stays bounded for large samples."""
    a = np.stack([sample(v) for v in values])  # (F, n)
    b = np.stack([sample(r) for r in references])  # (F, n_reference)
    if a.shape[0] != b.shape[0]:
        raise ValueError(f"{a.shape[0]} figures against {b.shape[0]} references")
    if a.shape[1] == 0 or b.shape[1] == 0:
        raise ValueError("both samples need at least one value")
    if resamples < 1:
        raise ValueError(f"resamples must be at least 1, got {resamples}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    rng = np.random.default_rng(seed)
    differences = _resampled_means(rng, a, resamples) - _resampled_means(rng, b, resamples)
    tail = (1.0 - confidence) / 2.0
    low, high = np.quantile(differences, [tail, 1.0 - tail], axis=1)  # each (F,)
    means = a.mean(axis=1) - b.mean(axis=1)
    return [
        Difference(difference=float(d), ci_low=float(lo), ci_high=float(hi))
        for d, lo, hi in zip(means, low, high, strict=True)
    ]


def _resampled_means(rng: np.random.Generator, figures: np.ndarray, resamples: int) -> np.ndarray:
    """The means of ``resamples`` resamples (with replacement, one set of indices for every
    row) of each row of ``figures`` (F, n): shape (F, resamples)."""
    n = figures.shape[1]
    rows = max(1, BOOTSTRAP_CHUNK // n)
    means = np.empty((figures.shape[0], resamples))
    for start in range(0, resamples, rows):
        stop = min(start + rows, resamples)
        picks = rng.integers(0, n, size=(stop - start, n))
        means[:, start:stop] = figures[:, picks].mean(axis=2)
    return means


def mann_whitney_p(values: Any, reference: Any) -> float:
    """The p value of the two-sided Mann–Whitney U test of ``values`` against ``reference``
    (:func:`scipy.stats.mannwhitneyu`, its default method: the exact distribution for small
    samples without ties, the normal approximation with continuity correction otherwise).
    Two samples of one and the same value (nothing to tell apart) have p = 1. ValueError for
    an empty sample."""
    from scipy.stats import mannwhitneyu

    a, b = sample(values), sample(reference)
    if len(a) == 0 or len(b) == 0:
        raise ValueError("both samples need at least one value")
    return float(mannwhitneyu(a, b, alternative="two-sided").pvalue)


def best_index(success_rate: Any, mean_recovery: Any, *, criterion: Criterion | str) -> int:
    """The index of the best of n figures (n,) under ``criterion``'s ordering
    (:func:`worker.operators.rank`: exact comparisons, the first of equals); ValueError when
    n = 0."""
    success, recovery = sample(success_rate), sample(mean_recovery)
    if len(success) == 0:
        raise ValueError("no figures to choose a best from")
    return int(rank(success, recovery, criterion=criterion)[0])


def best_so_far(
    success_rate: Any, mean_recovery: Any, *, criterion: Criterion | str
) -> tuple[np.ndarray, np.ndarray]:
    """Per generation, the figures of the best of that generation's and every earlier
    generation's best (the incumbent on a full tie, as the genetic algorithm keeps it), from the
    generations' bests' figures (G,); two arrays (G,)."""
    success, recovery = sample(success_rate), sample(mean_recovery)
    if success.shape != recovery.shape:
        raise ValueError(f"figures of different lengths: {success.shape}, {recovery.shape}")
    out_success, out_recovery = success.copy(), recovery.copy()
    for g in range(1, len(success)):
        pair = (out_success[g - 1 : g + 1], out_recovery[g - 1 : g + 1])
        if best_index(*pair, criterion=criterion) == 0:
            out_success[g], out_recovery[g] = out_success[g - 1], out_recovery[g - 1]
    return out_success, out_recovery


@dataclass(frozen=True, eq=False)
class RunCurve:
    """A run's best so far per recorded generation: ``generation`` (G,) ints from 0,
    ``success_rate`` (G,) in %, ``mean_recovery`` (G,) in the run's unit."""

    generation: np.ndarray
    success_rate: np.ndarray
    mean_recovery: np.ndarray

    @classmethod
    def of(cls, generations: Sequence[GenerationStats], criterion: Criterion | str) -> RunCurve:
        """The curve of a run's recorded generations (in generation order) under its
        criterion (:func:`best_so_far` of the generations' bests)."""
        ordered = sorted(generations, key=lambda g: g.generation)
        success, recovery = best_so_far(
            [g.best_success_rate for g in ordered],
            [g.best_mean_recovery for g in ordered],
            criterion=criterion,
        )
        generation = np.array([g.generation for g in ordered], dtype=np.int64)
        return cls(generation=generation, success_rate=success, mean_recovery=recovery)


@dataclass(frozen=True, eq=False)
class GroupRuns:
    """One group of a study as its figures draw it: a label, its runs' curves, and its runs'
    final figures (n,) (their best rule sets', in the runs' order)."""

    label: str
    curves: tuple[RunCurve, ...]
    success_rate: np.ndarray
    mean_recovery: np.ndarray
