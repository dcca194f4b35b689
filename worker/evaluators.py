"""Evaluators: the one seam between the genetic algorithm and the simulation.

An :class:`Evaluator` turns genomes of shape (n, 10) into a :class:`Fitness` (two arrays of
shape (n,): the figures over all of a genome's terrain × start lanes; and the same per terrain,
(n, T)). Every evaluator gives bit-identical fitness for the same genomes, because every
lane's outcome depends only on its own inputs (``sim.evaluate_lanes``) and the fitness is
computed from the concatenated outcome by ``sim.assemble`` in the same way everywhere.

- :class:`LocalEvaluator` runs all lanes in this process (with a ``check``: in short kernel
  calls with the check between them, :func:`worker.runners.evaluate_checked`, so that a job
  stops within seconds even when one generation takes long);
- :class:`RayEvaluator` runs them as Ray tasks in balanced strided chunks
  (:class:`worker.runners.RayRunner`) on whatever cluster ``ray.init`` finds;
- :class:`CachingEvaluator` wraps either and evaluates each distinct genome once per run;
- :class:`MeteredEvaluator` wraps any of them and measures what it did: wall time and lanes.

Ray is imported only when a :class:`RayEvaluator` is made.
"""

from __future__ import annotations

import time
from typing import Any, Protocol, runtime_checkable

import numpy as np

import sim
from sim import genome as gn
from worker.fitness import Fitness
from worker.runners import Check, Pace, RayRunner, evaluate_checked, evaluate_chunk


@runtime_checkable
class Evaluator(Protocol):
    """Anything that evaluates genomes over a fixed grid and problem."""

    def evaluate(self, genomes: np.ndarray) -> Fitness:
        """Fitness of ``genomes`` (shape (n, 10)); one entry per genome, in order."""
        ...


def fitness_of(
    genomes: np.ndarray, grid: sim.Grid, problem: sim.Problem, outcome: sim.Outcome
) -> Fitness:
    """Per-genome fitness (over all lanes and per terrain) from the outcome of all n·T·S lanes
    (genome × terrain × start order)."""
    if len(genomes) == 0:
        return _empty(problem)
    ev = sim.assemble(genomes, grid, problem, outcome)
    return Fitness(
        ev.success_rate, ev.mean_recovery, ev.terrain_success_rate, ev.terrain_mean_recovery
    )


def _empty(problem: sim.Problem) -> Fitness:
    terrains = len(problem.scenario.terrains)
    return Fitness(np.empty(0), np.empty(0), np.empty((0, terrains)), np.empty((0, terrains)))


class LocalEvaluator:
    """Evaluates all lanes in this process with one kernel call (with a ``check``: in short
    calls, the check between them; the fitness is the same)."""

    def __init__(self, problem: sim.Problem, grid: sim.Grid, check: Check | None = None) -> None:
        self.problem = problem
        self.grid = grid
        self.check = check
        #: The pace of the last checked kernel call: sizes the first call of the next batch.
        self.pace = Pace()

    def evaluate(self, genomes: np.ndarray) -> Fitness:
        genes = gn.validate(genomes) if len(genomes) else np.empty((0, gn.N_GENES))
        if len(genes) == 0:
            return _empty(self.problem)
        if self.check is None:
            outcome = evaluate_chunk(genes, self.problem, self.grid, 0, 1)
        else:
            outcome = evaluate_checked(genes, self.problem, self.grid, self.check, pace=self.pace)
        return fitness_of(genes, self.grid, self.problem, outcome)


class CachingEvaluator:
    """Evaluates each distinct genome once: elites and duplicates come from the cache.

    The key is the genome's float64 bytes (−0.0 normalised to 0.0). The cache lives as long as
    this object and is never saved: evaluation is deterministic, so a resumed run that evaluates
    its elites again gets the same numbers. ``hits`` and ``misses`` count genomes.
    """

    def __init__(self, inner: Evaluator) -> None:
        self.inner = inner
        self.hits = 0
        self.misses = 0
        self._cache: dict[bytes, np.ndarray] = {}  # [success, recovery, per terrain ...]

    def __len__(self) -> int:
        return len(self._cache)

    def evaluate(self, genomes: np.ndarray) -> Fitness:
        genes = (gn.validate(genomes) if len(genomes) else np.empty((0, gn.N_GENES))) + 0.0
        keys = [row.tobytes() for row in genes]
        missing: dict[bytes, int] = {}
        for i, key in enumerate(keys):
            if key not in self._cache and key not in missing:
                missing[key] = i
        if missing:
            fresh = self.inner.evaluate(genes[list(missing.values())])
            rows = np.column_stack((fresh.success_rate, fresh.mean_recovery, *fresh.per_terrain()))
            for j, key in enumerate(missing):
                self._cache[key] = rows[j]
        self.misses += len(missing)
        self.hits += len(keys) - len(missing)
        if not keys:
            return self.inner.evaluate(genes)
        values = np.array([self._cache[key] for key in keys], dtype=float)
        terrains = (values.shape[1] - 2) // 2
        return Fitness(
            values[:, 0], values[:, 1], values[:, 2 : 2 + terrains], values[:, 2 + terrains :]
        )


class MeteredEvaluator:
    """Wraps an evaluator and measures its work since the last :meth:`take`: the wall time of
    its ``evaluate`` calls (seconds) and the lanes the kernel ran for them.

    Lanes are genomes evaluated × the terrains × the grid's starts (``sim.lane_count``), the
    genomes evaluated being the cache misses of a :class:`CachingEvaluator` (its hits cost no
    lane), all of them for any other evaluator. A generation's figures are one :meth:`take`
    after its ``evaluate`` (:func:`worker.ga.evolve` calls it once per generation): its first
    generation runs population × terrains × starts lanes, a later one only its new genomes'.
    """

    def __init__(self, inner: Evaluator, grid: sim.Grid, terrains: tuple[float, ...]) -> None:
        self.inner = inner
        self.grid = grid
        self.terrains = terrains
        self.seconds = 0.0
        self.lanes = 0

    def evaluate(self, genomes: np.ndarray) -> Fitness:
        cached = self.inner if isinstance(self.inner, CachingEvaluator) else None
        before = 0 if cached is None else cached.misses
        start = time.perf_counter()
        fitness = self.inner.evaluate(genomes)
        self.seconds += time.perf_counter() - start
        new = len(genomes) if cached is None else cached.misses - before
        self.lanes += sim.lane_count(new, self.grid, self.terrains)
        return fitness

    def take(self) -> tuple[float, int]:
        """The seconds and lanes since the last take (then zero again)."""
        taken = (self.seconds, self.lanes)
        self.seconds, self.lanes = 0.0, 0
        return taken


class RayEvaluator(RayRunner):
    """Evaluates lanes as Ray tasks: a :class:`worker.runners.RayRunner` (see there for the
    cluster, the chunking and the fault handling; ``options`` are its keyword arguments) for one
    problem and grid.

    ``last_node_ids``: the Ray node id that ran each chunk of the last evaluation, in chunk order.
    """

    def __init__(self, problem: sim.Problem, grid: sim.Grid, **options: Any) -> None:
        super().__init__(**options)
        self.problem = problem
        self.grid = grid

    def evaluate(self, genomes: np.ndarray) -> Fitness:
        genes = gn.validate(genomes) if len(genomes) else np.empty((0, gn.N_GENES))
        if len(genes) == 0:
            self.last_node_ids = ()
            return _empty(self.problem)
        (outcome,) = self.run([(genes, self.problem, self.grid)])
        return fitness_of(genes, self.grid, self.problem, outcome)
