"""Contracts of one bred generation (SPEC §5): its parts, elites, children, mutants, newcomers."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from worker.fitness import Fitness
from worker.ga import Composition, composition, next_generation, parent_pool
from worker.operators import BINARY_GENES, REAL_GENES, random_genomes

BINARY = list(BINARY_GENES)
REAL = list(REAL_GENES)


@pytest.mark.parametrize(
    ("size", "parts"),
    [
        (50, (5, 15, 15, 15)),
        (10, (1, 3, 3, 3)),
        (12, (1, 4, 4, 3)),
        (20, (2, 6, 6, 6)),
        (25, (3, 8, 8, 6)),  # 2.5 → 3 and 7.5 → 8: half up
        (4, (1, 1, 1, 1)),
        (100, (10, 30, 30, 30)),
    ],
)
def test_composition_scales_with_the_population(size: int, parts: tuple[int, ...]) -> None:
    got = composition(size)
    assert (got.elites, got.children, got.mutants, got.random) == parts
    assert got.total == size


def test_composition_is_complete_and_non_negative_for_every_size() -> None:
    for size in range(4, 301):
        got = composition(size)
        assert got.total == size
        assert got.elites >= 1 and min(got.children, got.mutants, got.random) >= 0
    with pytest.raises(ValueError):
        composition(3)
    assert parent_pool(50) == 25 and parent_pool(11) == 5 and parent_pool(4) == 2


def _population(size: int, seed: int) -> tuple[np.ndarray, Fitness, np.ndarray]:
    """Random genomes with distinct success rates; returns them, the fitness and the ranking."""
    rng = np.random.default_rng(seed)
    genomes = random_genomes(rng, size)
    success = rng.permutation(size).astype(float)
    fitness = Fitness(success, np.zeros(size))
    return genomes, fitness, np.argsort(-success)


def _explained_by_pair(child: np.ndarray, pool: np.ndarray) -> bool:
    return any(((child == p) | (child == q)).all() for p, q in itertools.combinations(pool, 2))


@pytest.mark.parametrize(("size", "seed"), [(50, 0), (50, 1), (12, 2)])
def test_next_generation_parts(size: int, seed: int) -> None:
    genomes, fitness, order = _population(size, seed)
    before = genomes.copy()
    parts = composition(size)
    rng = np.random.default_rng(1000 + seed)  # a stream other than the population's
    bred = next_generation(rng, genomes, fitness, criterion="success_rate")
    assert np.array_equal(genomes, before)  # inputs untouched
    assert bred.shape == (size, 10)
    assert np.isin(bred[:, BINARY], (0.0, 1.0)).all()
    assert ((bred[:, REAL] >= 0.01) & (bred[:, REAL] <= 0.99)).all()

    e, c, m = parts.elites, parts.children, parts.mutants
    pool = genomes[order[: parent_pool(size)]]
    outside = genomes[order[parent_pool(size) :]]

    # Elites: the best genomes, unchanged, best first.
    assert np.array_equal(bred[:e], genomes[order[:e]])

    # Children: every gene from one of two parents of the best half.
    for child in bred[e : e + c]:
        assert _explained_by_pair(child, pool)

    # Mutants: a parent of the best half with only real genes redrawn, at least one of them.
    for mutant in bred[e + c : e + c + m]:
        same_binary = pool[(pool[:, BINARY] == mutant[BINARY]).all(axis=1)]
        kept = (same_binary[:, REAL] == mutant[REAL]) | ~np.isin(mutant[REAL], pool[:, REAL])
        assert kept.all(axis=1).any()
        assert not (pool == mutant).all(axis=1).any()  # differs from every parent
        assert not np.isin(mutant[REAL], outside[:, REAL]).any()

    # Newcomers: fresh random genomes.
    for newcomer in bred[e + c + m :]:
        assert not np.isin(newcomer[REAL], genomes[:, REAL]).any()


def test_children_and_mutants_never_descend_from_the_worse_half() -> None:
    genomes, fitness, order = _population(50, 3)
    worse = genomes[order[25:]]
    for seed in range(100, 105):
        bred = next_generation(
            np.random.default_rng(seed), genomes, fitness, criterion="success_rate"
        )
        assert not np.isin(bred[5:35, REAL], worse[:, REAL]).any()


def test_next_generation_uses_the_criterion() -> None:
    genomes = random_genomes(np.random.default_rng(4), 10)
    success = np.array([90.0, 10, 20, 30, 40, 50, 60, 70, 80, 85])
    recovery = np.array([50.0, 1, 2, 3, 4, 5, 6, 7, 8, 9])
    fitness = Fitness(success, recovery)
    by_success = next_generation(
        np.random.default_rng(0), genomes, fitness, criterion="success_rate"
    )
    by_time = next_generation(np.random.default_rng(0), genomes, fitness, criterion="recovery_time")
    assert np.array_equal(by_success[0], genomes[0])
    assert np.array_equal(by_time[0], genomes[1])


def test_next_generation_is_deterministic_and_checks_its_inputs() -> None:
    genomes, fitness, _ = _population(20, 5)
    a = next_generation(np.random.default_rng(9), genomes, fitness, criterion="recovery_time")
    b = next_generation(np.random.default_rng(9), genomes, fitness, criterion="recovery_time")
    assert np.array_equal(a, b)
    with pytest.raises(ValueError):
        next_generation(np.random.default_rng(0), genomes[:19], fitness, criterion="success_rate")
    with pytest.raises(ValueError):
        next_generation(
            np.random.default_rng(0), genomes, fitness, criterion="success_rate",
            parts=Composition(2, 6, 6, 5),
        )  # fmt: skip
