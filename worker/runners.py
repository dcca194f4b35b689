"""Lane runners: run batches of lanes (genomes × a start grid, one problem each) here or on Ray.

A *batch* is ``(genomes, problem, grid)``: the lanes ``sim.lanes(genomes, grid, terrains)``
(genome × terrain × start, over the terrains of the problem's scenario) of one
:class:`sim.Problem`. A runner turns a list of batches into one :class:`sim.Outcome` per
batch, in order. Every lane's outcome depends only on its own inputs, so every runner gives
bit-identical outcomes, however it splits the lanes.

- :class:`LocalRunner` runs each batch in this process, on all its threads (``sim.threads``);
- :class:`RayRunner` splits every batch into strided chunks, one per node-sized share of the
  cluster by default, and runs all chunks of all batches as Ray tasks (a task holds the CPUs
  of a node and runs its chunk on as many threads), submitted before one gather.

Either way a kernel call holds at most ``sim.LANES_PER_CALL`` lanes: a chunk of more lanes is
run in several calls (:func:`evaluate_chunk`), and a Ray batch has at least
``ceil(lanes / sim.LANES_PER_CALL)`` chunks, so a task's memory is bounded too.

A runner (and an evaluator, :mod:`worker.evaluators`) may be given a *check*: a callback the job
worker uses to stop a job within seconds (it raises when the job was cancelled or the worker
stops). With one, a local batch runs in short kernel calls (:func:`evaluate_checked`: about
:data:`CALL_SECONDS` each) with the check between them, and a Ray run calls it every
:data:`CALL_SECONDS` while it waits for its tasks (cancelling them when it raises). The outcome
is bit-identical to an unsplit run's.

The evaluators of the GA (:mod:`worker.evaluators`) and the analyses (:mod:`worker.analyses`)
run their lanes through these. Ray is imported only when a :class:`RayRunner` is made.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from types import TracebackType
from typing import Any, Protocol, Self

import numpy as np

import sim
from worker.raycluster import start_ray, stop_ray

#: (genomes (n, 10), problem, grid).
Batch = tuple[np.ndarray, sim.Problem, sim.Grid]

#: Runs chunk ``chunk`` of ``chunks`` of the lanes of a batch (:func:`batch_lanes`) — the lanes
#: ``chunk::chunks`` — : (genomes, problem, grid, chunk, chunks) -> those lanes' outcome.
ChunkRunner = Callable[[np.ndarray, sim.Problem, sim.Grid, int, int], "sim.Outcome"]

#: Called between kernel calls of a run that may be stopped: raises to stop it.
Check = Callable[[], None]
#: Seconds of kernel work one call of a checked run aims at (the check runs between calls).
CALL_SECONDS = 1.0
#: Lane-steps (lanes × RK4 steps per lane, :mod:`worker.budget`) a second of the slowest lanes
#: (those that run to t_max): the size of the first call of a checked batch, before its pace is
#: measured, is this much work of ``call_seconds``.
SLOWEST_LANE_STEPS_PER_SECOND = 50_000_000

#: Chunks per task-sized share of the cluster that a :class:`RayRunner` makes of each batch
#: by default (BENCHMARKS.md: one, when a task holds a whole node).
CHUNKS_PER_TASK = 1


class LaneRunner(Protocol):
    """Anything that runs batches of lanes and returns one outcome per batch, in order."""

    def run(self, batches: Sequence[Batch]) -> list[sim.Outcome]: ...

    def check(self) -> None:
        """Call the runner's check, if it has one (raises when the run must stop)."""
        ...


def evaluate_chunk(
    genomes: np.ndarray,
    problem: sim.Problem,
    grid: sim.Grid,
    chunk: int,
    chunks: int,
    threads: int | None = None,
) -> sim.Outcome:
    """The outcome of lanes ``chunk::chunks`` of the genome × terrain × start lanes of
    ``genomes`` (n, 10) over the terrains of ``problem.scenario`` and the grid, on ``threads``
    threads (None: those in force, all cores by default).

    Strided chunks mix every genome, terrain and region of the grid, so chunks cost about the
    same however unequal the genomes are (the elites, children and mutants of a generation are
    far more expensive than its random newcomers, and they come first).
    """
    terrains = problem.scenario.terrains
    lanes = range(chunk, batch_lanes(len(genomes), problem, grid), chunks)
    table = sim.lane_range(len(genomes), grid, terrains, lanes)
    return sim.evaluate_lanes(
        genomes, table.genome_index, table.alpha0, table.k0, problem,
        step_height=table.step_height, threads=threads,
    )  # fmt: skip


@dataclasses.dataclass
class Pace:
    """The lanes a second of the last kernel call of a checked run of one problem and grid
    (None before the first): the first call of the next batch of the same lanes' kind is sized
    by it (:func:`evaluate_checked`) rather than by the slowest lanes' bound."""

    lanes_per_second: float | None = None


def evaluate_checked(
    genomes: np.ndarray,
    problem: sim.Problem,
    grid: sim.Grid,
    check: Check,
    *,
    call_seconds: float = CALL_SECONDS,
    pace: Pace | None = None,
) -> sim.Outcome:
    """The outcome of all lanes of ``genomes`` (n, 10) over the terrains of ``problem.scenario``
    and the grid (as :func:`evaluate_chunk` with one chunk), run in kernel calls of about
    ``call_seconds`` each, ``check()`` before every call (it raises to stop the run).

    The lanes are taken in a fixed shuffled order, so that every call is a sample of the whole
    batch (lanes of one region of the grid, or of one genome, cost alike) and its pace predicts
    the next call's. The first call holds ``call_seconds`` of
    :data:`SLOWEST_LANE_STEPS_PER_SECOND` of the lanes' upper-bound work — or, given the
    ``pace`` of an earlier batch of the same problem and grid (updated after every call), as
    many lanes as that pace says fit ``call_seconds`` (an evaluator's generations then do not
    each start again from a few lanes a call, which leave threads idle) —; each next one as many
    lanes as the last one's pace says fit ``call_seconds`` (at most twice as many, at least 1, at
    most ``sim.LANES_PER_CALL``). Lanes are independent, so the split does not change the
    outcome.
    """
    total = batch_lanes(len(genomes), problem, grid)
    table = sim.lane_range(len(genomes), grid, problem.scenario.terrains, range(total))
    order = np.random.default_rng(0).permutation(total)
    first = int(SLOWEST_LANE_STEPS_PER_SECOND * call_seconds) // problem.max_steps_per_lane
    if pace is not None and pace.lanes_per_second is not None:
        first = int(pace.lanes_per_second * call_seconds)
    size = max(1, min(sim.LANES_PER_CALL, first))
    parts, start = [], 0
    while start < total:
        check()
        which = order[start : start + size]
        began = time.monotonic()
        index, alpha0, k0, heights = (column[which] for column in table)
        parts.append(sim.evaluate_lanes(genomes, index, alpha0, k0, problem, step_height=heights))
        rate = len(which) / max(time.monotonic() - began, 1e-6)  # lanes a second
        size = max(1, min(sim.LANES_PER_CALL, 2 * len(which), int(rate * call_seconds)))
        if pace is not None:
            pace.lanes_per_second = rate
        start += len(which)
    shuffled = concatenate_outcomes(parts)
    fields = {}
    for field in dataclasses.fields(sim.Outcome):
        values = getattr(shuffled, field.name)
        fields[field.name] = np.empty_like(values)
        fields[field.name][order] = values
    return sim.Outcome(**fields)


def concatenate_outcomes(parts: list[sim.Outcome]) -> sim.Outcome:
    """The outcome of consecutive lane sets, in order."""
    if len(parts) == 1:
        return parts[0]
    names = [field.name for field in dataclasses.fields(sim.Outcome)]
    fields = {name: np.concatenate([getattr(p, name) for p in parts]) for name in names}
    return sim.Outcome(**fields)


def batch_lanes(n_genomes: int, problem: sim.Problem, grid: sim.Grid) -> int:
    """How many lanes a batch of n genomes has: n × the scenario's terrains × the grid."""
    return sim.lane_count(n_genomes, grid, problem.scenario.terrains)


def chunk_count(lanes: int, chunks: int) -> int:
    """How many chunks to make: ``chunks``, but enough that none has more than
    ``sim.LANES_PER_CALL`` lanes, at least 1 and at most one per lane."""
    return max(1, min(max(chunks, -(-lanes // sim.LANES_PER_CALL)), lanes))


def interleave_outcomes(parts: list[sim.Outcome]) -> sim.Outcome:
    """All lanes' outcome from the outcomes of chunks ``0::C`` … ``C−1::C`` (C = len(parts))."""
    count = len(parts)
    merged = {}
    for field in dataclasses.fields(sim.Outcome):
        pieces = [getattr(p, field.name) for p in parts]
        out = np.empty(sum(len(x) for x in pieces), dtype=pieces[0].dtype)
        for chunk, piece in enumerate(pieces):
            out[chunk::count] = piece
        merged[field.name] = out
    return sim.Outcome(**merged)


class LocalRunner:
    """Runs each batch in this process, on all its threads; with a ``check``, in short kernel
    calls with the check between them (:func:`evaluate_checked`)."""

    def __init__(self, check: Check | None = None, *, call_seconds: float = CALL_SECONDS) -> None:
        self._check = check
        self.call_seconds = call_seconds

    def run(self, batches: Sequence[Batch]) -> list[sim.Outcome]:
        check = self._check
        if check is None:
            return [evaluate_chunk(g, problem, grid, 0, 1) for g, problem, grid in batches]
        return [
            evaluate_checked(g, problem, grid, check, call_seconds=self.call_seconds)
            for g, problem, grid in batches
        ]

    def check(self) -> None:
        if self._check is not None:
            self._check()


class RayRunner:
    """Runs batches as Ray tasks, each batch in balanced strided chunks sized to the CPUs.

    Cluster: :func:`worker.raycluster.start_ray` — an already initialised Ray is used as it is;
    otherwise the runner connects to the cluster at ``RAY_ADDRESS`` when that is set
    (``num_cpus`` is then ignored), or starts a new local one with ``num_cpus`` CPUs (all when
    None). :meth:`close` shuts down (or disconnects from) only a Ray that this runner
    initialised.

    Chunks: each task holds ``cpus_per_task`` CPUs (None, the default: as many as the smallest
    node with CPUs has, so that a task fills a node) and runs its chunk on that many threads,
    whose lanes the kernel hands out one at a time to whichever thread is free, so the threads
    of a task finish together. Per batch, C = :func:`chunk_count` (lanes, task slots ×
    ``chunks_per_task``) strided lane sets ``c::C`` (see :func:`evaluate_chunk`), where the
    task slots are the cluster's CPUs (``ray.cluster_resources()``) // ``cpus_per_task``. A
    chunk costs the sum of its own lanes' work, and strided chunks cost about the same (within a
    few percent, BENCHMARKS.md); more chunks per task let a node that finishes early take
    another, at a few milliseconds per task. Each distinct (problem, grid) is ``ray.put`` once
    per runner, the genomes once per batch; all chunk tasks of all batches are submitted before
    one ``ray.get``.

    Faults: Ray re-runs a task whose worker died up to ``max_retries`` times; a chunk that still
    fails with a system error (worker crashed, node died, object lost) is resubmitted by the
    driver up to ``resubmits`` more times. Errors raised by the simulation itself are not retried.

    ``last_node_ids``: the Ray node id that ran each chunk of the last run, in submission order.
    ``run_chunk`` replaces :func:`evaluate_chunk` (fault-injection tests use it). ``check``:
    called every :data:`CALL_SECONDS` while the tasks run; when it raises, every task of the run
    is cancelled (``ray.cancel(force=True)``) and the error goes on.
    """

    def __init__(
        self,
        *,
        num_cpus: int | None = None,
        cpus_per_task: int | None = None,
        chunks_per_task: int = CHUNKS_PER_TASK,
        max_retries: int = 3,
        resubmits: int = 2,
        run_chunk: ChunkRunner = evaluate_chunk,
        check: Check | None = None,
    ) -> None:
        import ray

        too_few_cpus = cpus_per_task is not None and cpus_per_task < 1
        if too_few_cpus or chunks_per_task < 1 or max_retries < 0 or resubmits < 0:
            raise ValueError(
                "cpus_per_task and chunks_per_task must be >= 1, max_retries and resubmits >= 0"
            )
        self.cpus_per_task = cpus_per_task
        self.chunks_per_task = chunks_per_task
        self.max_retries = max_retries
        self.resubmits = resubmits
        self.run_chunk = run_chunk
        self._check = check
        self.last_node_ids: tuple[str, ...] = ()
        self._owns_ray = start_ray(num_cpus)
        self._settings: dict[tuple[sim.Problem, sim.Grid], Any] = {}
        self._task = ray.remote(_run_remote_chunk)
        self._retryable: tuple[type[BaseException], ...] = (
            ray.exceptions.WorkerCrashedError,
            ray.exceptions.NodeDiedError,
            ray.exceptions.ObjectLostError,
        )

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Shut Ray down if this runner initialised it."""
        if self._owns_ray:
            stop_ray()
        self._owns_ray = False

    def check(self) -> None:
        if self._check is not None:
            self._check()

    def _wait(self, refs: list[Any]) -> None:
        """Wait until every task of ``refs`` ended, calling the check every
        :data:`CALL_SECONDS`; when it raises, cancel them all."""
        import ray

        if self._check is None:
            return
        pending = list(refs)
        try:
            while pending:
                self._check()
                _, pending = ray.wait(pending, num_returns=len(pending), timeout=CALL_SECONDS)
        except BaseException:
            for ref in refs:
                ray.cancel(ref, force=True)
            raise

    def cluster_cpus(self) -> int:
        """CPUs in the cluster now (at least 1)."""
        import ray

        return max(1, int(ray.cluster_resources().get("CPU", 1)))

    def task_cpus(self) -> int:
        """CPUs each task holds: ``cpus_per_task``, or the CPUs of the smallest alive node that
        has any (at least 1)."""
        import ray

        if self.cpus_per_task is not None:
            return self.cpus_per_task
        nodes = ray.nodes()  # type: ignore[no-untyped-call]
        sizes = [node["Resources"].get("CPU", 0) for node in nodes if node["Alive"]]
        return max(1, int(min((size for size in sizes if size >= 1), default=1)))

    def run(self, batches: Sequence[Batch]) -> list[sim.Outcome]:
        import ray

        task_cpus = self.task_cpus()
        slots = max(1, self.cluster_cpus() // task_cpus)
        plan: list[tuple[Any, Any, int, int]] = []  # (genomes ref, settings ref, chunk, chunks)
        shape: list[int] = []  # chunks per batch
        for genomes, problem, grid in batches:
            chunks = chunk_count(
                batch_lanes(len(genomes), problem, grid), slots * self.chunks_per_task
            )
            genomes_ref, settings_ref = ray.put(genomes), self._settings_ref(problem, grid)
            plan += [(genomes_ref, settings_ref, chunk, chunks) for chunk in range(chunks)]
            shape.append(chunks)

        def submit(task: int) -> Any:
            options = {"max_retries": self.max_retries, "num_cpus": task_cpus}
            return self._task.options(**options).remote(*plan[task])

        results = self._gather(submit, len(plan))
        self.last_node_ids = tuple(node for node, _ in results)
        parts = [out for _, out in results]
        ends = np.cumsum(shape)
        return [interleave_outcomes(parts[e - n : e]) for n, e in zip(shape, ends, strict=True)]

    def _settings_ref(self, problem: sim.Problem, grid: sim.Grid) -> Any:
        import ray

        key = (problem, grid)
        if key not in self._settings:
            self._settings[key] = ray.put((problem, grid, self.run_chunk))
        return self._settings[key]

    def _gather(self, submit: Callable[[int], Any], count: int) -> list[tuple[str, sim.Outcome]]:
        """Submit every task, get them all; resubmit those that failed with a system error."""
        import ray

        refs = {task: submit(task) for task in range(count)}
        results: dict[int, tuple[str, sim.Outcome]] = {}
        for attempt in range(self.resubmits + 1):
            try:
                self._wait(list(refs.values()))
                results.update(zip(refs, ray.get(list(refs.values())), strict=True))
                break
            except self._retryable:
                failed: dict[int, BaseException] = {}
                for task, ref in refs.items():
                    try:
                        results[task] = ray.get(ref)
                    except self._retryable as exc:
                        failed[task] = exc
                if attempt == self.resubmits:
                    raise next(iter(failed.values())) from None
                refs = {task: submit(task) for task in failed}
        return [results[task] for task in range(count)]


def _run_remote_chunk(
    genomes: np.ndarray,
    settings: tuple[sim.Problem, sim.Grid, ChunkRunner],
    chunk: int,
    chunks: int,
) -> tuple[str, sim.Outcome]:
    """Body of the Ray task: (the node id that ran it, the chunk's outcome), on as many threads
    as the task holds CPUs."""
    import ray

    problem, grid, run_chunk = settings
    context = ray.get_runtime_context()
    assigned = context.get_assigned_resources()  # type: ignore[no-untyped-call]
    sim.set_threads(max(1, int(assigned.get("CPU", 1))))
    return context.get_node_id(), run_chunk(genomes, problem, grid, chunk, chunks)
