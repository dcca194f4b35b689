"""The Ray evaluator on a local 2-CPU cluster: identical to the local one, and fault tolerant."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

import sim
from worker.analyses import AnalysisSpec, run_analysis
from worker.evaluators import CachingEvaluator, LocalEvaluator, RayEvaluator
from worker.fitness import Fitness
from worker.ga import evolve
from worker.runners import ChunkRunner, LocalRunner, RayRunner, evaluate_chunk
from worker.settings import EvolutionSettings

ray = pytest.importorskip("ray")

SettingsFactory = Callable[..., EvolutionSettings]


@pytest.fixture(scope="module")
def cluster() -> Iterator[None]:
    """A fresh local Ray with 2 CPUs for this module."""
    with pytest.MonkeyPatch.context() as patch:
        patch.delenv("RAY_ADDRESS", raising=False)
        if ray.is_initialized():
            ray.shutdown()
        ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
        try:
            yield
        finally:
            ray.shutdown()


def _bits(fitness: Fitness) -> tuple[bytes, bytes]:
    return fitness.success_rate.tobytes(), fitness.mean_recovery.tobytes()


def _attempts(log: Path) -> list[int]:
    return [int(line) for line in log.read_text().split()] if log.exists() else []


def crashing_runner(marker: Path, log: Path, *, always: bool = False) -> ChunkRunner:
    """A chunk runner whose worker process dies (os._exit) on the first attempt of one chunk.

    The first attempt to create ``marker`` wins and crashes; every attempt appends its chunk's
    chunk index to ``log``. With ``always``, every attempt crashes. (A closure, so Ray pickles it
    by value: the workers cannot import this test module.)
    """

    def run(
        genomes: np.ndarray, problem: sim.Problem, grid: sim.Grid, chunk: int, chunks: int
    ) -> sim.Outcome:
        with open(log, "a") as out:
            out.write(f"{chunk}\n")
        try:
            os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            crash = True
        except FileExistsError:
            crash = always
        if crash:
            os._exit(1)
        return evaluate_chunk(genomes, problem, grid, chunk, chunks)

    return run


@pytest.mark.parametrize("mode", ["online", "offline"])
def test_ray_fitness_is_bit_identical_to_local(
    cluster: None, mode: str, genomes: np.ndarray, small_grid: sim.Grid
) -> None:
    problem = sim.make_problem(
        mode, scenario=sim.Scenario(t_max=5.0), rules=sim.Rules(max_episodes=10)
    )
    local = LocalEvaluator(problem, small_grid).evaluate(genomes)
    evaluator = RayEvaluator(problem, small_grid, cpus_per_task=1, chunks_per_task=3)
    assert evaluator.cluster_cpus() == 2
    assert _bits(evaluator.evaluate(genomes)) == _bits(local)
    # 8 genomes × 16 starts in 2 CPUs × 3 chunks, all run on this machine's one node.
    node = ray.get_runtime_context().get_node_id()
    assert evaluator.last_node_ids == (node,) * 6
    evaluator.close()
    assert ray.is_initialized()  # it did not start Ray, so it does not stop it


def threads_runner(log: Path) -> ChunkRunner:
    """A chunk runner that appends the kernel threads it runs on to ``log``, then runs."""

    def run(
        genomes: np.ndarray, problem: sim.Problem, grid: sim.Grid, chunk: int, chunks: int
    ) -> sim.Outcome:
        with open(log, "a") as out:
            out.write(f"{sim.threads()}\n")
        return evaluate_chunk(genomes, problem, grid, chunk, chunks)

    return run


def test_by_default_one_task_fills_the_node_on_all_its_threads(
    cluster: None, genomes: np.ndarray, small_grid: sim.Grid, tmp_path: Path
) -> None:
    problem = sim.make_problem("offline", scenario=sim.Scenario(t_max=5.0))
    log = tmp_path / "threads"
    evaluator = RayEvaluator(problem, small_grid, run_chunk=threads_runner(log))
    assert evaluator.task_cpus() == 2  # the one node's CPUs
    fitness = evaluator.evaluate(genomes)
    assert len(evaluator.last_node_ids) == 1  # one chunk: 2 CPUs // 2 per task × 1
    assert _attempts(log) == [2]  # run on both threads
    assert _bits(fitness) == _bits(LocalEvaluator(problem, small_grid).evaluate(genomes))


def test_ray_evolution_equals_local_evolution(
    cluster: None, small_settings: SettingsFactory
) -> None:
    settings = small_settings()
    local = evolve(settings, CachingEvaluator(LocalEvaluator(settings.problem(), settings.grid)))
    remote = evolve(settings, CachingEvaluator(RayEvaluator(settings.problem(), settings.grid)))
    assert remote.to_json() == local.to_json()


def test_a_worker_killed_mid_evaluation_is_retried_by_ray(
    cluster: None, genomes: np.ndarray, tmp_path: Path, small_grid: sim.Grid
) -> None:
    problem = sim.make_problem("online", scenario=sim.Scenario(t_max=5.0))
    marker, log = tmp_path / "crashed", tmp_path / "attempts"
    evaluator = RayEvaluator(
        problem,
        small_grid,
        cpus_per_task=1,
        chunks_per_task=2,
        max_retries=2,
        resubmits=0,
        run_chunk=crashing_runner(marker, log),
    )
    fitness = evaluator.evaluate(genomes)
    assert marker.exists()
    attempts = _attempts(log)
    assert len(attempts) == 4 + 1  # 4 chunks, one of them twice
    assert len(set(attempts)) == 4
    assert _bits(fitness) == _bits(LocalEvaluator(problem, small_grid).evaluate(genomes))


def test_a_crashed_chunk_is_resubmitted_by_the_driver(
    cluster: None, genomes: np.ndarray, tmp_path: Path, small_grid: sim.Grid
) -> None:
    problem = sim.make_problem("online", scenario=sim.Scenario(t_max=5.0))
    marker, log = tmp_path / "crashed", tmp_path / "attempts"
    evaluator = RayEvaluator(
        problem,
        small_grid,
        cpus_per_task=1,
        chunks_per_task=2,
        max_retries=0,
        resubmits=1,
        run_chunk=crashing_runner(marker, log),
    )
    fitness = evaluator.evaluate(genomes)
    assert marker.exists() and len(_attempts(log)) == 5
    assert _bits(fitness) == _bits(LocalEvaluator(problem, small_grid).evaluate(genomes))


def test_a_chunk_that_always_crashes_fails_the_evaluation(
    cluster: None, genomes: np.ndarray, tmp_path: Path, small_grid: sim.Grid
) -> None:
    problem = sim.make_problem("online", scenario=sim.Scenario(t_max=5.0))
    marker, log = tmp_path / "crashed", tmp_path / "attempts"
    runner = crashing_runner(marker, log, always=True)
    evaluator = RayEvaluator(problem, small_grid, max_retries=0, resubmits=1, run_chunk=runner)
    with pytest.raises(ray.exceptions.WorkerCrashedError):
        evaluator.evaluate(genomes[:2])


def test_simulation_errors_are_not_retried(cluster: None, tmp_path: Path) -> None:
    log = tmp_path / "attempts"

    def broken(
        genomes: np.ndarray, problem: sim.Problem, grid: sim.Grid, chunk: int, chunks: int
    ) -> sim.Outcome:
        with open(log, "a") as out:
            out.write(f"{chunk}\n")
        raise RuntimeError("kernel bug")

    problem = sim.make_problem("online", scenario=sim.Scenario(t_max=5.0))
    one_start = sim.Grid(sim.Axis(70.0, 70.0, 1), sim.Axis(20_000.0, 20_000.0, 1))
    evaluator = RayEvaluator(problem, one_start, run_chunk=broken)  # 1 lane: 1 chunk
    genome = np.array([[1, 0, 0, 0.5, 0.5, 1, 0, 0, 0.5, 0.5]], dtype=float)
    with pytest.raises(ray.exceptions.RayTaskError, match="kernel bug"):
        evaluator.evaluate(genome)
    assert _attempts(log) == [0]  # tried once: neither Ray nor the driver retried it


def test_an_analysis_on_ray_equals_the_local_one(cluster: None, small_grid: sim.Grid) -> None:
    spec = AnalysisSpec(
        kind="step_sweep",
        mode="online",
        genome=(0, 1, 0, 0.927211, 0.3963, 0, 1, 1, 0.0400397, 0.718711),
        grid=small_grid,
        scenario=sim.Scenario(t_max=5.0, step_time=2.0),
        step_heights=(-0.5, 0.0, 0.1),
    )
    runner = RayRunner(cpus_per_task=1, chunks_per_task=2)
    remote = run_analysis(spec, runner)
    assert len(runner.last_node_ids) == 6 * 4  # 3 heights × (rule, baseline) × 4 chunks
    assert remote == run_analysis(spec, LocalRunner())


@pytest.mark.parametrize(
    "options",
    [{"cpus_per_task": 0}, {"cpus_per_task": -1}, {"chunks_per_task": 0}, {"max_retries": -1}],
)
def test_bad_runner_options_are_refused(cluster: None, options: dict[str, int]) -> None:
    with pytest.raises(ValueError, match="must be >= "):
        RayRunner(**options)


def sleeping_runner(seconds: float) -> ChunkRunner:
    """A chunk runner that sleeps ``seconds`` before its chunk (a closure: pickled by value)."""

    def run(
        genomes: np.ndarray, problem: sim.Problem, grid: sim.Grid, chunk: int, chunks: int
    ) -> sim.Outcome:
        import time

        time.sleep(seconds)
        return evaluate_chunk(genomes, problem, grid, chunk, chunks)

    return run


def test_a_check_that_raises_cancels_the_tasks(
    cluster: None, genomes: np.ndarray, small_grid: sim.Grid
) -> None:
    """The check runs every CALL_SECONDS while the tasks run; when it raises, the run stops at
    once (not after the tasks' 120 s) and the cluster's CPUs are free for the next run."""
    import time

    calls: list[float] = []

    def check() -> None:
        calls.append(time.monotonic())
        if len(calls) == 3:
            raise InterruptedError("cancelled")

    problem = sim.make_problem("online", scenario=sim.Scenario(t_max=5.0))
    began = time.monotonic()
    with pytest.raises(InterruptedError, match="cancelled"):
        RayRunner(run_chunk=sleeping_runner(120), check=check).run([(genomes, problem, small_grid)])
    assert time.monotonic() - began < 30 and len(calls) == 3
    (outcome,) = RayRunner().run([(genomes, problem, small_grid)])
    (local,) = LocalRunner().run([(genomes, problem, small_grid)])
    assert outcome.success.tobytes() == local.success.tobytes()
