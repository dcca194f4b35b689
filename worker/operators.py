"""Genetic operators on genomes (SPEC §3, §5): small pure functions on NumPy arrays.

Every function takes an explicit :class:`numpy.random.Generator` (the only source of randomness)
and keyword-only hyperparameters, and never modifies its inputs. A genome is a float array of
shape (10,); a batch of m genomes has shape (m, 10). Genes at ``BINARY_GENES`` (indices 0, 1, 2,
5, 6, 7) are 0.0 or 1.0; genes at ``REAL_GENES`` (indices 3, 4, 8, 9) are in [0.01, 0.99].

Each function documents its draws; the same generator state and inputs give the same result.
"""

from __future__ import annotations

import numpy as np

from sim.genome import AMOUNT_MAX, AMOUNT_MIN, BINARY_GENES, N_GENES, REAL_GENES
from worker.fitness import Criterion

__all__ = [
    "BINARY_GENES",
    "N_GENES",
    "REAL_GENES",
    "mutate",
    "random_genomes",
    "rank",
    "two_point_crossover",
]

_BINARY = np.array(BINARY_GENES)
_REAL = np.array(REAL_GENES)


def random_genomes(
    rng: np.random.Generator, n: int, *, low: float = AMOUNT_MIN, high: float = AMOUNT_MAX
) -> np.ndarray:
    """n random genomes, shape (n, 10).

    Binary genes are 0 or 1 with equal odds; real genes are uniform in [low, high) (SPEC §5:
    [0.01, 0.99]). Draws: the (n, 6) binary genes, then the (n, 4) real genes.
    """
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    genomes = np.empty((n, N_GENES))
    genomes[:, _BINARY] = rng.integers(0, 2, size=(n, len(_BINARY)))
    genomes[:, _REAL] = rng.uniform(low, high, size=(n, len(_REAL)))
    return genomes


def two_point_crossover(
    rng: np.random.Generator, parent_a: np.ndarray, parent_b: np.ndarray
) -> np.ndarray:
    """Two-point crossover: a child per pair of parents, same shape as the parents.

    Two distinct cut points 1 <= i < j <= 10 are drawn uniformly per child (as DEAP's
    ``cxTwoPoint``); the child is ``a[:i] + b[i:j] + a[j:]`` (the last part may be empty), so it
    takes every gene from one of its parents and at least one from each (gene 1 always from a;
    callers draw the parents' order at random). Shapes: (10,) or (m, 10).
    """
    a, b, single = _pair(parent_a, parent_b)
    m = len(a)
    # Distinct cut points from {1, …, 10}: the first uniform on 10 values, the second on the
    # other 9. Draws: both of shape (m,), in that order.
    first = rng.integers(1, N_GENES + 1, size=m)
    second = rng.integers(1, N_GENES, size=m)
    second = np.where(second >= first, second + 1, second)
    lo, hi = np.minimum(first, second), np.maximum(first, second)
    position = np.arange(N_GENES)
    from_b = (position >= lo[:, None]) & (position < hi[:, None])
    child = np.where(from_b, b, a)
    return child[0] if single else child


def mutate(
    rng: np.random.Generator,
    parent: np.ndarray,
    *,
    probability: float = 0.5,
    low: float = AMOUNT_MIN,
    high: float = AMOUNT_MAX,
) -> np.ndarray:
    """A mutant per parent: each real gene redrawn uniformly in [low, high) with ``probability``.

    At least one real gene is redrawn: a mask that selects none is drawn again (so the mask is
    uniform over the non-empty subsets when probability = 1/2). Binary genes are untouched.
    Draws: the (m, 4) masks, again for the rows without any gene selected until none is left,
    then a full (m, 4) block of new values (the unselected ones are discarded).
    Shapes: (10,) or (m, 10).
    """
    if not 0 < probability <= 1:
        raise ValueError(f"probability must be in (0, 1], got {probability}")
    single = np.ndim(parent) == 1
    genomes = np.array(parent, dtype=float, ndmin=2, copy=True)
    _check_genomes(genomes)
    m = len(genomes)
    mask = rng.random((m, len(_REAL))) < probability
    empty = ~mask.any(axis=1)
    while empty.any():
        mask[empty] = rng.random((int(empty.sum()), len(_REAL))) < probability
        empty = ~mask.any(axis=1)
    values = rng.uniform(low, high, size=(m, len(_REAL)))
    real = genomes[:, _REAL]
    genomes[:, _REAL] = np.where(mask, values, real)
    return genomes[0] if single else genomes


def rank(
    success_rate: np.ndarray, mean_recovery: np.ndarray, *, criterion: Criterion | str
) -> np.ndarray:
    """Indices of the genomes from best to worst, shape (n,).

    ``success_rate`` (percent) and ``mean_recovery`` have shape (n,).
    - ``success_rate``: higher success rate first; ties broken by lower mean recovery;
    - ``recovery_time``: lower mean recovery first; ties broken by higher success rate.
    Genomes equal on both figures keep their index order (the sort is stable), so the ranking is
    deterministic. Comparisons are exact (no tolerance).
    """
    success = np.asarray(success_rate, dtype=float)
    recovery = np.asarray(mean_recovery, dtype=float)
    if success.ndim != 1 or success.shape != recovery.shape:
        raise ValueError(
            f"fitness arrays must be 1-D of equal length: {success.shape}, {recovery.shape}"
        )
    if np.isnan(success).any() or np.isnan(recovery).any():
        raise ValueError("fitness must not contain NaN")
    index = np.arange(len(success))
    # np.lexsort sorts by the last key first; the index key makes full ties explicit.
    if Criterion(criterion) is Criterion.SUCCESS_RATE:
        return np.lexsort((index, recovery, -success))
    return np.lexsort((index, -success, recovery))


def _pair(parent_a: np.ndarray, parent_b: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    a = np.asarray(parent_a, dtype=float)
    b = np.asarray(parent_b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"parents must have the same shape, got {a.shape} and {b.shape}")
    single = a.ndim == 1
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    _check_genomes(a)
    return a, b, single


def _check_genomes(genomes: np.ndarray) -> None:
    if genomes.ndim != 2 or genomes.shape[1] != N_GENES:
        raise ValueError(f"genomes must have shape (10,) or (m, 10), got {genomes.shape}")
