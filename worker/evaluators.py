"""Evaluators: the one seam between the genetic algorithm and the simulation.

An :class:`Evaluator` turns genomes of shape (n, 10) into a :class:`Fitness` (two arrays of
shape (n,)). Every evaluator gives bit-identical fitness for the same genomes, because every
lane's outcome depends only on its own inputs (``sim.evaluate_lanes``) and the fitness is
computed from the concatenated outcome by ``sim.assemble`` in the same way everywhere.

- :class:`LocalEvaluator` runs all lanes in this process;
- :class:`RayEvaluator` splits the lanes (genome × start, genome-major) into balanced contiguous
  chunks and runs them as Ray tasks on whatever cluster ``ray.init`` finds;
- :class:`CachingEvaluator` wraps either and evaluates each distinct genome once per run.

Ray is imported only when a :class:`RayEvaluator` is made.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from types import TracebackType
from typing import Any, Protocol, runtime_checkable

import numpy as np

import sim
from sim import genome as gn
from worker.fitness import Fitness

#: Runs chunk ``chunk`` of ``chunks`` of ``sim.lanes(genomes, grid)`` — the lanes
#: ``chunk::chunks`` — : (genomes, problem, grid, chunk, chunks) -> those lanes' outcome.
ChunkRunner = Callable[[np.ndarray, sim.Problem, sim.Grid, int, int], sim.Outcome]

_OUTCOME_FIELDS = ("success", "recovery", "alpha", "k", "distance", "episodes", "hops")


@runtime_checkable
class Evaluator(Protocol):
    """Anything that evaluates genomes over a fixed grid and problem."""

    def evaluate(self, genomes: np.ndarray) -> Fitness:
        """Fitness of ``genomes`` (shape (n, 10)); one entry per genome, in order."""
        ...


def evaluate_chunk(
    genomes: np.ndarray, problem: sim.Problem, grid: sim.Grid, chunk: int, chunks: int
) -> sim.Outcome:
    """The outcome of lanes ``chunk::chunks`` of the genome-major lanes of ``genomes`` (n, 10).

    Strided chunks mix every genome and every region of the grid, so chunks cost about the same
    however unequal the genomes are (the elites, children and mutants of a generation are far
    more expensive than its random newcomers, and they come first).
    """
    genome_index, alpha0, k0 = sim.lanes(genomes, grid)
    window = slice(chunk, None, chunks)
    return sim.evaluate_lanes(genomes, genome_index[window], alpha0[window], k0[window], problem)


def fitness_of(
    genomes: np.ndarray, grid: sim.Grid, problem: sim.Problem, outcome: sim.Outcome
) -> Fitness:
    """Per-genome fitness from the genome-major outcome of all n·S lanes."""
    if len(genomes) == 0:
        return Fitness(np.empty(0), np.empty(0))
    evaluation = sim.assemble(genomes, grid, problem, outcome)
    return Fitness(evaluation.success_rate, evaluation.mean_recovery)


def chunk_count(lanes: int, chunks: int) -> int:
    """How many chunks to make: ``chunks``, but at least 1 and at most one per lane."""
    return max(1, min(chunks, lanes))


def interleave_outcomes(parts: list[sim.Outcome]) -> sim.Outcome:
    """All lanes' outcome from the outcomes of chunks ``0::C`` … ``C−1::C`` (C = len(parts))."""
    count = len(parts)
    merged = {}
    for name in _OUTCOME_FIELDS:
        pieces = [getattr(p, name) for p in parts]
        out = np.empty(sum(len(x) for x in pieces), dtype=pieces[0].dtype)
        for chunk, piece in enumerate(pieces):
            out[chunk::count] = piece
        merged[name] = out
    return sim.Outcome(**merged)


class LocalEvaluator:
    """Evaluates all lanes in this process with one kernel call."""

    def __init__(self, problem: sim.Problem, grid: sim.Grid) -> None:
        self.problem = problem
        self.grid = grid

    def evaluate(self, genomes: np.ndarray) -> Fitness:
        genes = gn.validate(genomes) if len(genomes) else np.empty((0, gn.N_GENES))
        if len(genes) == 0:
            return Fitness(np.empty(0), np.empty(0))
        outcome = evaluate_chunk(genes, self.problem, self.grid, 0, 1)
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
        self._cache: dict[bytes, tuple[float, float]] = {}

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
            for j, key in enumerate(missing):
                self._cache[key] = (float(fresh.success_rate[j]), float(fresh.mean_recovery[j]))
        self.misses += len(missing)
        self.hits += len(keys) - len(missing)
        values = np.array([self._cache[key] for key in keys], dtype=float).reshape(-1, 2)
        return Fitness(values[:, 0], values[:, 1])


class RayEvaluator:
    """Evaluates lanes as Ray tasks, in balanced strided chunks sized to the cluster's CPUs.

    Cluster: an already initialised Ray is used as it is; otherwise ``ray.init`` connects to the
    cluster at ``RAY_ADDRESS`` when that is set (``num_cpus`` is then ignored), or starts a new
    local one (``address="local"``: never a cluster some ``ray start`` left running on this
    machine, which a bare ``ray.init()`` would join) with ``num_cpus`` CPUs (all when None),
    without the dashboard and without worker logs.
    :meth:`close` shuts down only a Ray that this evaluator started.

    Chunks: per evaluation, C = ``max(1, min(lanes, CPUs × chunks_per_cpu))`` strided lane sets
    ``c::C`` (see :func:`evaluate_chunk`), CPUs from ``ray.cluster_resources()``. One chunk per
    CPU is the default: every kernel call pays for its longest lane, so fewer, larger chunks
    finish sooner. The settings (problem,
    grid, chunk runner) are ``ray.put`` once per evaluator, the genomes once per evaluation; all
    chunk tasks are submitted before one ``ray.get``.

    Faults: Ray re-runs a task whose worker died up to ``max_retries`` times; a chunk that still
    fails with a system error (worker crashed, node died, object lost) is resubmitted by the
    driver up to ``resubmits`` more times. Errors raised by the simulation itself are not retried.

    ``last_node_ids``: the Ray node id that ran each chunk of the last evaluation, in chunk order.
    ``run_chunk`` replaces :func:`evaluate_chunk` (fault-injection tests use it).
    """

    def __init__(
        self,
        problem: sim.Problem,
        grid: sim.Grid,
        *,
        num_cpus: int | None = None,
        chunks_per_cpu: int = 1,
        max_retries: int = 3,
        resubmits: int = 2,
        run_chunk: ChunkRunner = evaluate_chunk,
    ) -> None:
        import ray

        if chunks_per_cpu < 1 or max_retries < 0 or resubmits < 0:
            raise ValueError("chunks_per_cpu must be >= 1, max_retries and resubmits >= 0")
        self.problem = problem
        self.grid = grid
        self.chunks_per_cpu = chunks_per_cpu
        self.max_retries = max_retries
        self.resubmits = resubmits
        self.last_node_ids: tuple[str, ...] = ()
        self._owns_ray = False
        if not ray.is_initialized():
            if os.environ.get("RAY_ADDRESS"):
                ray.init(log_to_driver=False)
            else:
                ray.init(
                    address="local", num_cpus=num_cpus, include_dashboard=False, log_to_driver=False
                )
                self._owns_ray = True
        self._settings = ray.put((problem, grid, run_chunk))
        self._task = ray.remote(_run_remote_chunk)
        self._retryable: tuple[type[BaseException], ...] = (
            ray.exceptions.WorkerCrashedError,
            ray.exceptions.NodeDiedError,
            ray.exceptions.ObjectLostError,
        )

    def __enter__(self) -> RayEvaluator:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Shut Ray down if this evaluator started it."""
        import ray

        if self._owns_ray and ray.is_initialized():
            ray.shutdown()
        self._owns_ray = False

    def cluster_cpus(self) -> int:
        """CPUs in the cluster now (at least 1)."""
        import ray

        return max(1, int(ray.cluster_resources().get("CPU", 1)))

    def evaluate(self, genomes: np.ndarray) -> Fitness:
        import ray

        genes = gn.validate(genomes) if len(genomes) else np.empty((0, gn.N_GENES))
        if len(genes) == 0:
            self.last_node_ids = ()
            return Fitness(np.empty(0), np.empty(0))
        chunks = chunk_count(len(genes) * self.grid.size, self.cluster_cpus() * self.chunks_per_cpu)
        genomes_ref = ray.put(genes)

        def submit(chunk: int) -> Any:
            task = self._task.options(max_retries=self.max_retries)
            return task.remote(genomes_ref, self._settings, chunk, chunks)

        results = self._gather(submit, chunks)
        self.last_node_ids = tuple(node for node, _ in results)
        outcome = interleave_outcomes([out for _, out in results])
        return fitness_of(genes, self.grid, self.problem, outcome)

    def _gather(self, submit: Callable[[int], Any], count: int) -> list[tuple[str, sim.Outcome]]:
        """Submit every chunk, get them all; resubmit those that failed with a system error."""
        import ray

        refs = {chunk: submit(chunk) for chunk in range(count)}
        results: dict[int, tuple[str, sim.Outcome]] = {}
        for attempt in range(self.resubmits + 1):
            try:
                results.update(zip(refs, ray.get(list(refs.values())), strict=True))
                break
            except self._retryable:
                failed: dict[int, BaseException] = {}
                for chunk, ref in refs.items():
                    try:
                        results[chunk] = ray.get(ref)
                    except self._retryable as exc:
                        failed[chunk] = exc
                if attempt == self.resubmits:
                    raise next(iter(failed.values())) from None
                refs = {chunk: submit(chunk) for chunk in failed}
        return [results[chunk] for chunk in range(count)]


def _run_remote_chunk(
    genomes: np.ndarray,
    settings: tuple[sim.Problem, sim.Grid, ChunkRunner],
    chunk: int,
    chunks: int,
) -> tuple[str, sim.Outcome]:
    """Body of the Ray task: (the node id that ran it, the chunk's outcome)."""
    import ray

    problem, grid, run_chunk = settings
    return ray.get_runtime_context().get_node_id(), run_chunk(genomes, problem, grid, chunk, chunks)
