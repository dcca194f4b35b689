"""The genetic algorithm of SPEC §5: breeding one generation, and the generation loop.

Generations. Generation 0 is the random initial population. A run of ``settings.generations``
= G evaluates G populations, generations 0 … G−1 (the default G = 100 evaluates 100 populations;
G = 0 evaluates nothing). Each :func:`step` evaluates the current population, records it and
breeds the next one, so a state after g steps holds generation g, bred but not yet evaluated
(the last step breeds a population that the run never evaluates, which lets a finished run be
extended: G generations, then more, equal one longer run). The best-so-far is the best genome
of everything evaluated, under the run's criterion, the earliest one on a full tie (since the
elites survive unchanged, it is also the best of the last evaluated generation).

Terrain sets. A scenario with ``step_heights`` evaluates every genome on each terrain (one
evaluator call, all terrain × start lanes); the evaluator's figures are the means over all of
a genome's lanes, and ``settings.aggregate`` folds the per-terrain figures into the two the
criterion ranks (:meth:`worker.fitness.Fitness.aggregated`: ``mean`` keeps the lane means,
``min`` takes the worst terrain's). Every record keeps the per-terrain figures of its genome.

Randomness. ``numpy.random.default_rng(seed)`` (PCG64) seeds the run; its bit state is saved in
every :class:`GAState` after breeding, so a resumed run draws exactly the same numbers. Fitness
is deterministic, so neither the number of workers nor a cache changes anything.

Composition of a generation of P genomes (:func:`composition`; SPEC §5 for P = 50: 5/15/15/15):
elites = max(1, round(P/10)), children = round(3P/10), mutants = round(3P/10), random = the rest,
where round is half up (computed exactly in integers: (P + 5) // 10 and (3P + 5) // 10).
P = 10: 1/3/3/3; P = 12: 1/4/4/3; P = 4: 1/1/1/1. Parents are drawn from the best
max(2, P // 2) genomes (the best 50%, rounded down). Order in the new population: elites (best
first), children, mutants, random genomes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from worker.evaluators import Evaluator
from worker.fitness import Criterion, Fitness
from worker.operators import mutate, random_genomes, rank, two_point_crossover
from worker.results import GenerationStats
from worker.settings import MIN_POPULATION, EvolutionSettings
from worker.state import Best, GAState

__all__ = [
    "Composition",
    "EvolutionSettings",
    "GAState",
    "composition",
    "evolve",
    "initial_state",
    "next_generation",
    "parent_pool",
    "step",
]


@dataclass(frozen=True)
class Composition:
    """How many genomes of each kind make up a generation."""

    elites: int
    children: int
    mutants: int
    random: int

    @property
    def total(self) -> int:
        return self.elites + self.children + self.mutants + self.random


def composition(population: int) -> Composition:
    """The parts of a generation of ``population`` genomes (see the module docstring)."""
    if population < MIN_POPULATION:
        raise ValueError(f"population must be >= {MIN_POPULATION}, got {population}")
    elites = max(1, (population + 5) // 10)
    children = mutants = (3 * population + 5) // 10
    return Composition(elites, children, mutants, population - elites - children - mutants)


def parent_pool(population: int) -> int:
    """How many of the best genomes may be parents: the best 50%, at least 2."""
    return max(2, population // 2)


def next_generation(
    rng: np.random.Generator,
    population: np.ndarray,
    fitness: Fitness,
    *,
    criterion: Criterion | str,
    parts: Composition | None = None,
    mutation_probability: float = 0.5,
) -> np.ndarray:
    """The next generation, shape (P, 10), from an evaluated ``population`` of shape (P, 10).

    Elites are the best ``parts.elites`` genomes, unchanged; each child is the two-point
    crossover of two distinct parents drawn uniformly from the parent pool; each mutant is a
    parent drawn uniformly from the pool with its real genes mutated; the rest is random.
    Draws, in order: the children's parents, their cut points, the mutants' parents, their
    masks and new genes, the random genomes.
    """
    genomes = np.asarray(population, dtype=float)
    size = len(genomes)
    if genomes.ndim != 2 or len(fitness) != size:
        raise ValueError(f"population {genomes.shape} and fitness ({len(fitness)}) do not match")
    parts = parts or composition(size)
    if parts.total != size:
        raise ValueError(f"composition {parts} does not add up to the population {size}")
    order = rank(fitness.success_rate, fitness.mean_recovery, criterion=criterion)
    pool = genomes[order[: parent_pool(size)]]

    first = rng.integers(0, len(pool), size=parts.children)
    second = rng.integers(0, len(pool) - 1, size=parts.children)
    second = np.where(second >= first, second + 1, second)  # distinct from the first
    children = two_point_crossover(rng, pool[first], pool[second])

    mutant_parents = rng.integers(0, len(pool), size=parts.mutants)
    mutants = mutate(rng, pool[mutant_parents], probability=mutation_probability)

    newcomers = random_genomes(rng, parts.random)
    return np.concatenate([genomes[order[: parts.elites]], children, mutants, newcomers])


def initial_state(settings: EvolutionSettings) -> GAState:
    """The state before generation 0 is evaluated: ``settings.population`` random genomes."""
    rng = np.random.default_rng(settings.seed)
    population = random_genomes(rng, settings.population)
    return GAState(generation=0, population=population, rng_state=rng.bit_generator.state)


def step(state: GAState, settings: EvolutionSettings, evaluator: Evaluator) -> GAState:
    """One generation: evaluate ``state.population``, record it, breed the next population."""
    _check_compatible(state, settings)
    genomes = state.population
    terrains = settings.scenario.terrains
    evaluated = evaluator.evaluate(np.array(genomes))
    if len(evaluated) != len(genomes) or evaluated.terrain_count != len(terrains):
        raise ValueError(
            f"the evaluator returned {len(evaluated)} fitness values on {evaluated.terrain_count}"
            f" terrains for {len(genomes)} genomes on {len(terrains)}"
        )
    fitness = evaluated.aggregated(settings.aggregate, settings.criterion)
    order = rank(fitness.success_rate, fitness.mean_recovery, criterion=settings.criterion)
    top = int(order[0])
    stats = GenerationStats.of(state.generation, genomes, fitness, top, terrains)
    candidate = Best(
        genomes[top], fitness.success_rate[top], fitness.mean_recovery[top], state.generation,
        tuple(stats.terrains or ()),
    )  # fmt: skip
    best = candidate if state.best is None else _better(state.best, candidate, settings.criterion)
    rng = state.rng()
    bred = next_generation(rng, genomes, fitness, criterion=settings.criterion)
    return GAState(
        generation=state.generation + 1,
        population=bred,
        rng_state=rng.bit_generator.state,
        evaluated=genomes,
        fitness=fitness,
        best=best,
        history=(*state.history, stats),
    )


def evolve(
    settings: EvolutionSettings,
    evaluator: Evaluator,
    *,
    state: GAState | None = None,
    on_generation: Callable[[GAState], None] | None = None,
) -> GAState:
    """Run (or resume from ``state``) until ``settings.generations`` generations are evaluated.

    ``on_generation`` is called with the new state after every generation (e.g. to checkpoint
    it or report progress). Returns the final state; a state already at or past the target is
    returned unchanged.
    """
    current = initial_state(settings) if state is None else state
    _check_compatible(current, settings)
    while current.generation < settings.generations:
        current = step(current, settings, evaluator)
        if on_generation is not None:
            on_generation(current)
    return current


def _better(incumbent: Best, candidate: Best, criterion: Criterion) -> Best:
    """The better of two, the incumbent (evaluated earlier) on a full tie."""
    order = rank(
        np.array([incumbent.success_rate, candidate.success_rate]),
        np.array([incumbent.mean_recovery, candidate.mean_recovery]),
        criterion=criterion,
    )
    return incumbent if order[0] == 0 else candidate


def _check_compatible(state: GAState, settings: EvolutionSettings) -> None:
    if len(state.population) != settings.population:
        raise ValueError(
            f"the state has a population of {len(state.population)}, "
            f"the settings {settings.population}"
        )
