"""Contracts of the genetic operators and of the two ranking criteria (SPEC §3, §5)."""

from __future__ import annotations

import numpy as np
import pytest

from worker.operators import (
    BINARY_GENES,
    REAL_GENES,
    mutate,
    random_genomes,
    rank,
    two_point_crossover,
)

BINARY = list(BINARY_GENES)
REAL = list(REAL_GENES)


def _valid(genomes: np.ndarray) -> bool:
    binary, real = genomes[..., BINARY], genomes[..., REAL]
    return bool(np.isin(binary, (0.0, 1.0)).all() and ((real >= 0.01) & (real <= 0.99)).all())


def test_binary_and_real_gene_indices() -> None:
    assert BINARY == [0, 1, 2, 5, 6, 7]
    assert REAL == [3, 4, 8, 9]


def test_random_genomes_are_valid_and_balanced() -> None:
    genomes = random_genomes(np.random.default_rng(0), 4000)
    assert genomes.shape == (4000, 10)
    assert _valid(genomes)
    # Equal odds for binary genes, uniform real genes (loose bounds: 4000 draws per gene).
    assert np.allclose(genomes[:, BINARY].mean(axis=0), 0.5, atol=0.04)
    assert np.allclose(genomes[:, REAL].mean(axis=0), 0.5, atol=0.03)
    assert genomes[:, REAL].min() < 0.02 and genomes[:, REAL].max() > 0.98


def test_random_genomes_depend_only_on_the_generator() -> None:
    a = random_genomes(np.random.default_rng(3), 5)
    b = random_genomes(np.random.default_rng(3), 5)
    c = random_genomes(np.random.default_rng(4), 5)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert random_genomes(np.random.default_rng(0), 0).shape == (0, 10)


def test_crossover_takes_every_gene_from_one_parent_in_three_segments() -> None:
    rng = np.random.default_rng(1)
    a = random_genomes(rng, 500)
    b = random_genomes(rng, 500)
    b[:, BINARY] = 1.0 - a[:, BINARY]  # parents that differ in every gene
    child = two_point_crossover(rng, a, b)
    assert child.shape == a.shape
    assert _valid(child)
    from_a, source_b = child == a, child == b
    assert (from_a ^ source_b).all()
    # Cut points 1 <= i < j <= 10: the first gene from a, one contiguous segment from b.
    assert from_a[:, 0].all()
    assert source_b.any(axis=1).all()
    for row in source_b:
        positions = np.flatnonzero(row)
        assert np.array_equal(positions, np.arange(positions[0], positions[-1] + 1))
        assert positions[0] >= 1
    # Every cut is used: each gene 2…10 comes from b in some child, and the segment from b
    # sometimes reaches the end and sometimes stops before it.
    assert source_b[:, 1:].any(axis=0).all()
    assert 0 < source_b[:, 9].mean() < 1
    # 45 equally likely (i, j): gene 10 comes from b when j = 10, i.e. 9 / 45 of the time.
    assert abs(source_b[:, 9].mean() - 0.2) < 0.05


def test_crossover_of_single_genomes_and_inputs_unchanged() -> None:
    rng = np.random.default_rng(2)
    a, b = random_genomes(rng, 2)
    a0, b0 = a.copy(), b.copy()
    child = two_point_crossover(rng, a, b)
    assert child.shape == (10,)
    assert ((child == a) | (child == b)).all()
    assert not np.array_equal(child, a) and not np.array_equal(child, b)
    assert np.array_equal(a, a0) and np.array_equal(b, b0)


def test_mutants_differ_only_in_real_genes_and_in_at_least_one() -> None:
    rng = np.random.default_rng(5)
    parents = random_genomes(rng, 2000)
    before = parents.copy()
    mutants = mutate(rng, parents)
    assert np.array_equal(parents, before)
    assert _valid(mutants)
    assert np.array_equal(mutants[:, BINARY], parents[:, BINARY])
    changed = mutants[:, REAL] != parents[:, REAL]
    assert changed.any(axis=1).all()
    # Probability ½ each, conditioned on at least one: mean count 4·½ / (1 − 1/16) = 32/15.
    assert abs(changed.sum(axis=1).mean() - 32 / 15) < 0.1
    assert np.allclose(changed.mean(axis=0), 8 / 15, atol=0.05)


def test_mutate_single_genome() -> None:
    rng = np.random.default_rng(6)
    parent = random_genomes(rng, 1)[0]
    mutant = mutate(rng, parent)
    assert mutant.shape == (10,)
    assert np.array_equal(mutant[BINARY], parent[BINARY])
    assert (mutant[REAL] != parent[REAL]).any()


@pytest.mark.parametrize("probability", [0.0, 1.5])
def test_mutate_rejects_bad_probability(probability: float) -> None:
    with pytest.raises(ValueError):
        mutate(
            np.random.default_rng(0),
            random_genomes(np.random.default_rng(0), 1),
            probability=probability,
        )


def test_rank_success_rate_breaks_ties_by_lower_recovery() -> None:
    success = np.array([50.0, 75.0, 75.0, 10.0, 75.0, 50.0])
    recovery = np.array([3.0, 9.0, 4.0, 1.0, 4.0, 2.0])
    order = rank(success, recovery, criterion="success_rate")
    # 75% first: recovery 4 (indices 2 and 4, full tie: index order), then 9; then 50%: 2, 3.
    assert order.tolist() == [2, 4, 1, 5, 0, 3]


def test_rank_recovery_time_breaks_ties_by_higher_success() -> None:
    success = np.array([50.0, 75.0, 75.0, 10.0, 75.0, 50.0])
    recovery = np.array([3.0, 9.0, 4.0, 1.0, 4.0, 3.0])
    order = rank(success, recovery, criterion="recovery_time")
    # recovery 1; then 3 (indices 0 and 5 tie on both: index order); then 4 (2, 4); then 9.
    assert order.tolist() == [3, 0, 5, 2, 4, 1]
    order = rank(np.array([10.0, 90.0]), np.array([5.0, 5.0]), criterion="recovery_time")
    assert order.tolist() == [1, 0]


def test_rank_full_ties_keep_index_order_and_bad_input_is_refused() -> None:
    flat = np.full(7, 12.5)
    assert rank(flat, flat, criterion="success_rate").tolist() == list(range(7))
    assert rank(flat, flat, criterion="recovery_time").tolist() == list(range(7))
    with pytest.raises(ValueError):
        rank(np.array([1.0, np.nan]), np.array([1.0, 2.0]), criterion="success_rate")
    with pytest.raises(ValueError):
        rank(np.array([1.0]), np.array([1.0, 2.0]), criterion="success_rate")
    with pytest.raises(ValueError):
        rank(flat, flat, criterion="fastest")
