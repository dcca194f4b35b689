"""The in-process evaluator, the cache and lane chunking (worker.runners): all bit-identical to
sim.evaluate; the meter counts the lanes the kernel was given."""

from __future__ import annotations

import time

import numpy as np
import pytest

import sim
from worker.evaluators import (
    CachingEvaluator,
    Evaluator,
    LocalEvaluator,
    MeteredEvaluator,
    fitness_of,
)
from worker.fitness import Fitness
from worker.runners import chunk_count, evaluate_chunk, interleave_outcomes


class CountingEvaluator:
    """Records the genomes it is asked to evaluate; fitness from the real local evaluator."""

    def __init__(self, inner: Evaluator) -> None:
        self.inner = inner
        self.calls: list[np.ndarray] = []

    def evaluate(self, genomes: np.ndarray) -> Fitness:
        self.calls.append(np.array(genomes))
        return self.inner.evaluate(genomes)


def _bits(fitness: Fitness) -> tuple[bytes, bytes]:
    return fitness.success_rate.tobytes(), fitness.mean_recovery.tobytes()


@pytest.mark.parametrize("mode", ["online", "offline"])
def test_local_evaluator_matches_sim_evaluate(
    mode: str, genomes: np.ndarray, small_grid: sim.Grid
) -> None:
    scenario = sim.Scenario(t_max=5.0)
    rules = sim.Rules(max_episodes=10)
    problem = sim.make_problem(mode, scenario=scenario, rules=rules)
    got = LocalEvaluator(problem, small_grid).evaluate(genomes)
    ref = sim.evaluate(genomes, mode, grid=small_grid, scenario=scenario, rules=rules)
    assert isinstance(LocalEvaluator(problem, small_grid), Evaluator)
    assert _bits(got) == (ref.success_rate.tobytes(), ref.mean_recovery.tobytes())
    assert len(got) == len(genomes)
    # The small grid must discriminate, or the other tests prove little.
    assert len(np.unique(got.success_rate)) >= 2 and len(np.unique(got.mean_recovery)) >= 3


@pytest.mark.parametrize(
    ("lanes", "chunks", "expected"),
    [(10, 3, 3), (5, 8, 5), (1, 1, 1), (7, 0, 1), (4 * sim.LANES_PER_CALL + 1, 2, 5)],
)
def test_chunk_count_is_at_least_one_and_at_most_one_per_lane(
    lanes: int, chunks: int, expected: int
) -> None:
    assert chunk_count(lanes, chunks) == expected


@pytest.mark.parametrize("chunks", [3, 11])
def test_any_chunking_gives_identical_fitness(
    chunks: int, genomes: np.ndarray, small_grid: sim.Grid
) -> None:
    problem = sim.make_problem("online", scenario=sim.Scenario(t_max=5.0))
    whole = LocalEvaluator(problem, small_grid).evaluate(genomes)
    lanes = len(genomes) * small_grid.size
    parts = [evaluate_chunk(genomes, problem, small_grid, c, chunks) for c in range(chunks)]
    assert sum(len(p.success) for p in parts) == lanes
    outcome = interleave_outcomes(parts)
    reference = evaluate_chunk(genomes, problem, small_grid, 0, 1)
    for name in ("success", "recovery", "alpha", "k", "distance", "episodes", "hops"):
        assert getattr(outcome, name).tobytes() == getattr(reference, name).tobytes(), name
    assert _bits(fitness_of(genomes, small_grid, problem, outcome)) == _bits(whole)


def test_cache_evaluates_each_distinct_genome_once(
    genomes: np.ndarray, small_grid: sim.Grid
) -> None:
    problem = sim.make_problem("online", scenario=sim.Scenario(t_max=5.0))
    local = LocalEvaluator(problem, small_grid)
    counting = CountingEvaluator(local)
    cached = CachingEvaluator(counting)

    first = cached.evaluate(genomes)  # rows 2 and 5 are the same genome
    assert _bits(first) == _bits(local.evaluate(genomes))
    assert len(counting.calls) == 1 and len(counting.calls[0]) == 7
    assert (cached.misses, cached.hits, len(cached)) == (7, 1, 7)

    again = genomes[[4, 0, 4, 7]]
    assert _bits(cached.evaluate(again)) == _bits(local.evaluate(again))
    assert len(counting.calls) == 1  # nothing new to evaluate

    fresh = genomes.copy()
    fresh[:, 3] = 0.5
    mixed = np.concatenate([genomes[:2], fresh[:3]])
    assert _bits(cached.evaluate(mixed)) == _bits(local.evaluate(mixed))
    assert len(counting.calls) == 2
    assert np.array_equal(counting.calls[1], fresh[:3])


def test_cache_key_ignores_the_sign_of_zero(genomes: np.ndarray, small_grid: sim.Grid) -> None:
    problem = sim.make_problem("online", scenario=sim.Scenario(t_max=5.0))
    counting = CountingEvaluator(LocalEvaluator(problem, small_grid))
    cached = CachingEvaluator(counting)
    one = genomes[:1].copy()
    one[0, [0, 1, 2, 5, 6, 7]] = 0.0
    negated = one.copy()
    negated[one == 0] = -0.0  # same genome, zeros negated
    assert np.signbit(negated[0, [0, 1, 2, 5, 6, 7]]).all() and np.array_equal(negated, one)
    cached.evaluate(one)
    cached.evaluate(negated)
    assert len(counting.calls) == 1
    assert (cached.misses, cached.hits) == (1, 1)


def test_empty_input(small_grid: sim.Grid) -> None:
    problem = sim.make_problem("online", scenario=sim.Scenario(t_max=5.0))
    empty = np.empty((0, 10))
    assert len(LocalEvaluator(problem, small_grid).evaluate(empty)) == 0
    assert len(CachingEvaluator(LocalEvaluator(problem, small_grid)).evaluate(empty)) == 0


def test_the_meter_counts_the_lanes_the_kernel_was_given(
    genomes: np.ndarray, small_grid: sim.Grid
) -> None:
    """Behind a cache: the genomes it passed on (the misses) × starts × terrains; without one:
    every genome's. The seconds are the calls' wall time; a take starts the count again."""
    problem = sim.make_problem("online", scenario=sim.Scenario(t_max=5.0))
    terrains = problem.scenario.terrains
    counting = CountingEvaluator(LocalEvaluator(problem, small_grid))
    metered = MeteredEvaluator(CachingEvaluator(counting), small_grid, terrains)
    fresh = genomes.copy()
    fresh[:, 3] = 0.5
    for batch, new in (
        (genomes, 7),
        (genomes[[4, 0, 4]], 0),
        (np.concatenate([genomes, fresh[:2]]), 2),
    ):
        calls = len(counting.calls)
        start = time.perf_counter()
        metered.evaluate(batch)
        elapsed = time.perf_counter() - start
        seconds, lanes = metered.take()
        given = sum(len(call) for call in counting.calls[calls:])
        assert given == new and lanes == given * small_grid.size * len(terrains)
        assert 0 < seconds <= elapsed
    assert metered.take() == (0.0, 0)
    plain = MeteredEvaluator(LocalEvaluator(problem, small_grid), small_grid, terrains)
    plain.evaluate(genomes[[4, 0, 4]])
    assert plain.take()[1] == 3 * small_grid.size * len(terrains)
