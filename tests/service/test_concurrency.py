"""Job workers that run several jobs at once (``slipevo worker --concurrency N``; real worker
processes, SQLite and PostgreSQL):

- two workers of two slots each never run the same job (every job one attempt) nor more than two
  jobs at once each, and every job's result is the one it gets alone;
- ``--concurrency 2`` runs two jobs at once (their attempts overlap in the database's times),
  each with the genome, history and stability map of an uninterrupted run of its own;
- cancelling one of two jobs running side by side ends that one within seconds and leaves the
  other running to success (each job has its own check);
- SIGTERM of a worker that holds two jobs gives both back at their checkpoints; a new worker
  resumes them to the genomes of uninterrupted runs;
- two jobs on Ray in one worker share its one Ray cluster (started once for both, in this
  process) and get the results they get alone;
- a study (``POST /v1/studies`` on a real server) run by two workers, one of them killed
  (SIGKILL) while it holds two of the study's jobs, still succeeds, every job with the genome of
  an uninterrupted run.
"""

from __future__ import annotations

import itertools
import signal
import threading
import time
from collections.abc import Iterator
from datetime import datetime
from pathlib import Path
from typing import Any

import httpx
import pytest
from service_helpers import open_live_store
from small import TINY_GRID, slow_offline, small_settings
from subprocesses import Processes, free_port, upgraded, wait_for

from service.jobworker import JobWorker, best_map_spec
from service.records import Attempt, AttemptOutcome, Job, JobStatus
from service.settings import ServiceSettings
from service.store import Store
from worker.analyses import run_analysis
from worker.ga import evolve
from worker.run import evaluator_for, runner_for
from worker.settings import EvolutionSettings

pytestmark = pytest.mark.slow

WORKER_ENV = {
    "SLIPEVO_LEASE_SECONDS": "20",
    "SLIPEVO_HEARTBEAT_SECONDS": "0.5",
    "SLIPEVO_POLL_SECONDS": "0.1",
    "SLIPEVO_WORKERS": "local",
    "SLIPEVO_WORKER_NICE": "0",  # the waits below time a job's progress on a shared machine
}
#: Seconds within which a cancelled job must have ended (as tests/service/test_cancel.py).
CANCEL_WITHIN = 15


@pytest.fixture(params=["sqlite", "postgresql"])
def store(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Store]:
    yield from open_live_store(request.param, tmp_path)


@pytest.fixture
def processes(tmp_path: Path) -> Iterator[Processes]:
    running = Processes(tmp_path, env=WORKER_ENV)
    yield running
    running.stop_all(graceful=False)


def start_worker(processes: Processes, store: Store, *args: str, concurrency: int = 2) -> Any:
    url = str(store.url)  # type: ignore[attr-defined]
    return processes.start(
        "worker", "--database-url", url, "--concurrency", str(concurrency), *args
    )


def quick(seed: int) -> EvolutionSettings:
    """Three online generations of 6 genomes on 3 × 3 starts (well under a second each)."""
    return small_settings(seed=seed, population=6, grid=TINY_GRID)


def several_seconds(seed: int, generations: int = 4) -> EvolutionSettings:
    """Offline generations of 8 genomes on 16 × 16 starts over SPEC's ranges (about half a
    second each on two quiet cores)."""
    return slow_offline(seed=seed, population=8, starts=16, generations=generations)


def alone(settings: EvolutionSettings) -> dict[str, Any]:
    """What a job of ``settings`` gets run alone, uninterrupted, in this process: its best
    genome, its history of figures and the stability map of its best rule set."""
    with evaluator_for(settings, "local") as evaluator:
        final = evolve(settings, evaluator)
    assert final.best is not None
    with runner_for("local") as runner:
        stability = run_analysis(best_map_spec(settings, final.best.genome), runner)
    return {
        "genome": final.best.genome.tolist(),
        "history": final.history,
        "map": stability.model_dump(mode="json"),
    }


def as_run(store: Store, job: Job) -> dict[str, Any]:
    """The same of a job the service ran."""
    final = store.latest_checkpoint(job.id)
    assert final is not None and final.best is not None
    return {
        "genome": final.best.genome.tolist(),
        "history": final.history,
        "map": store.get_job(job.id).detail.result,
    }


def finished(store: Store, jobs: list[Job], timeout: float, processes: Processes) -> list[Job]:
    """The jobs once all are finished."""

    def all_finished() -> list[Job] | None:
        now = [store.get_job(job.id) for job in jobs]
        return now if all(job.status.finished for job in now) else None

    return wait_for(all_finished, timeout, processes.output)  # type: ignore[no-any-return]


def overlap(a: Attempt, b: Attempt) -> bool:
    """Whether two ended attempts ran at the same time at some moment (database times)."""
    assert a.ended_at is not None and b.ended_at is not None
    return a.started_at < b.ended_at and b.started_at < a.ended_at


def most_at_once(attempts: list[Attempt]) -> int:
    """The most of ``attempts`` (ended) that ran at one moment."""
    events: list[tuple[datetime, int]] = []
    for attempt in attempts:
        assert attempt.ended_at is not None
        events += [(attempt.started_at, 1), (attempt.ended_at, -1)]
    events.sort(key=lambda event: (event[0], event[1]))  # an end before a start at one time
    return max(itertools.accumulate(change for _, change in events))


def test_two_workers_never_run_the_same_job(store: Store, processes: Processes) -> None:
    settings = [quick(seed) for seed in range(1, 7)]
    jobs = [store.create_job(s)[0] for s in settings]
    workers = [start_worker(processes, store, "--until-idle") for _ in range(2)]
    for worker in workers:
        assert worker.wait(300) == 0, processes.output()
    done = finished(store, jobs, 5, processes)
    assert [job.status for job in done] == [JobStatus.SUCCEEDED] * len(jobs)
    assert [len(job.attempts) for job in done] == [1] * len(jobs), "a job ran more than once"
    by_worker: dict[str, list[Attempt]] = {}
    for job in done:
        by_worker.setdefault(job.attempts[0].worker_id, []).append(job.attempts[0])
    assert all(most_at_once(attempts) <= 2 for attempts in by_worker.values()), by_worker
    for job, each in zip(done, settings, strict=True):
        assert as_run(store, job) == alone(each), job.id


def test_concurrency_two_runs_two_jobs_at_once(store: Store, processes: Processes) -> None:
    settings = [several_seconds(seed) for seed in (21, 22)]
    jobs = [store.create_job(s)[0] for s in settings]
    worker = start_worker(processes, store, "--until-idle")
    assert worker.wait(300) == 0, processes.output()
    first, second = done = finished(store, jobs, 5, processes)
    assert [job.status for job in done] == [JobStatus.SUCCEEDED] * 2
    assert [len(job.attempts) for job in done] == [1, 1]
    assert first.attempts[0].worker_id == second.attempts[0].worker_id
    assert overlap(first.attempts[0], second.attempts[0]), (first.attempts, second.attempts)
    for job, each in zip(done, settings, strict=True):
        assert as_run(store, job) == alone(each), job.id


def test_cancelling_one_of_two_leaves_the_other_running(store: Store, processes: Processes) -> None:
    long = store.create_job(slow_offline(seed=6, population=50, starts=40, generations=3))[0]
    other_settings = several_seconds(seed=23, generations=6)
    other = store.create_job(other_settings)[0]
    worker = start_worker(processes, store, "--until-idle")
    running = lambda job: store.get_job(job.id).status == JobStatus.RUNNING  # noqa: E731
    wait_for(lambda: running(long) and running(other), 120, processes.output)
    wait_for(lambda: store.get_job(other.id).generations_done >= 1, 120, processes.output)
    assert running(long)
    store.request_cancel(long.id)
    asked = time.monotonic()
    wait_for(lambda: store.get_job(long.id).status.finished, CANCEL_WITHIN, processes.output)
    assert time.monotonic() - asked < CANCEL_WITHIN
    cancelled = store.get_job(long.id)
    assert cancelled.status == JobStatus.CANCELLED
    assert [a.outcome for a in cancelled.attempts] == [AttemptOutcome.CANCELLED]
    assert running(other), "the other job stopped with the cancelled one"
    assert worker.wait(300) == 0, processes.output()
    done = store.get_job(other.id)
    assert done.status == JobStatus.SUCCEEDED
    assert [a.outcome for a in done.attempts] == [AttemptOutcome.SUCCEEDED]
    assert as_run(store, done) == alone(other_settings)


def test_sigterm_gives_both_jobs_back_and_they_resume(store: Store, processes: Processes) -> None:
    settings = [several_seconds(seed, generations=6) for seed in (24, 25)]
    jobs = [store.create_job(s)[0] for s in settings]
    worker = start_worker(processes, store)
    read = lambda: [store.get_job(job.id) for job in jobs]  # noqa: E731
    wait_for(
        lambda: all(j.status == JobStatus.RUNNING and j.generations_done >= 1 for j in read()),
        120,
        processes.output,
    )
    worker.send_signal(signal.SIGTERM)
    assert worker.wait(60) == 0, processes.output()
    given_back = read()
    assert [job.status for job in given_back] == [JobStatus.QUEUED] * 2
    assert [[a.outcome for a in job.attempts] for job in given_back] == [
        [AttemptOutcome.RELEASED]
    ] * 2
    assert all(0 < job.generations_done < 6 for job in given_back), given_back
    resumed = start_worker(processes, store, "--until-idle")
    assert resumed.wait(300) == 0, processes.output()
    done = finished(store, jobs, 5, processes)
    assert [[a.outcome for a in job.attempts] for job in done] == [
        [AttemptOutcome.RELEASED, AttemptOutcome.SUCCEEDED]
    ] * 2
    for job, each in zip(done, settings, strict=True):
        assert as_run(store, job) == alone(each), job.id


#: The study of the kill test: 4 replicates of 5 offline generations of 8 genomes on 16 × 16
#: starts over SPEC's ranges (the jobs of :func:`several_seconds`).
STUDY = {
    "name": "killed mid-study",
    "base": {
        "mode": "offline",
        "criterion": "success_rate",
        "generations": 5,
        "population": 8,
        "seed": 31,
        "grid": {
            "angles": {"min": 20, "max": 90, "count": 16},
            "stiffness": {"min": 2_000, "max": 80_000, "count": 16},
        },
        "scenario": {"t_max": 100},
    },
    "replicates": 4,
}


def _healthy(client: httpx.Client) -> bool:
    try:
        return client.get("/healthz").status_code == 200
    except httpx.TransportError:
        return False


def test_a_study_survives_a_killed_worker(store: Store, processes: Processes) -> None:
    url, port = str(store.url), free_port()  # type: ignore[attr-defined]
    server = processes.start("serve", "--no-worker", "--port", str(port), "--database-url", url)
    client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=10)
    wait_for(lambda: _healthy(client), 60, lambda: processes.log(server))
    created = client.post("/v1/studies", json=STUDY)
    assert created.status_code == 201, created.text
    study = created.json()
    ids = [job["job_id"] for job in study["jobs"]]
    doomed = start_worker(processes, store)
    mine = f":{doomed.pid}:"

    def held() -> list[Job]:
        jobs = [store.get_job(job_id) for job_id in ids]
        return [
            j for j in jobs if j.status == JobStatus.RUNNING and mine in j.attempts[-1].worker_id
        ]

    wait_for(
        lambda: len(now := held()) == 2 and all(j.generations_done >= 1 for j in now),
        300,
        processes.output,
    )
    other = start_worker(processes, store, "--until-idle", concurrency=1)
    doomed.send_signal(signal.SIGKILL)
    doomed.wait()
    killed = {job.id for job in held()}
    assert len(killed) == 2, "the killed worker's jobs ended before it died"
    assert other.wait(600) == 0, processes.output()
    final = client.get(f"/v1/studies/{study['id']}").json()
    assert final["status"] == "succeeded", final
    for job_id in ids:
        job = store.get_job(job_id)
        outcomes = [a.outcome for a in job.attempts]
        if job_id in killed:
            assert outcomes == [AttemptOutcome.LEASE_EXPIRED, AttemptOutcome.SUCCEEDED]
            assert "is gone" in (job.attempts[0].error or "")
        else:
            assert outcomes[-1] == AttemptOutcome.SUCCEEDED
        settings = EvolutionSettings.from_dict(job.settings)
        assert as_run(store, job) == alone(settings), job_id


def test_two_jobs_on_ray_share_one_cluster(tmp_path: Path) -> None:
    """The jobs end apart (3 and 6 generations): had the first's evaluator owned Ray, its end
    would have shut the cluster down under the second (Ray would start a new one)."""
    import ray

    store = Store.open(upgraded(f"sqlite:///{tmp_path / 'ray.db'}"))
    nodes: set[str] = set()
    done = threading.Event()

    def watch() -> None:  # the Ray node this process is connected to, every 10 ms
        while not done.is_set():
            try:
                if ray.is_initialized():
                    nodes.add(ray.get_runtime_context().get_node_id())
            except Exception:  # shutting down or starting: the next look tells
                pass
            time.sleep(0.01)

    watcher = threading.Thread(target=watch)
    try:
        settings = [quick(41), small_settings(seed=42, population=6, grid=TINY_GRID, generations=6)]
        jobs = [store.create_job(s)[0] for s in settings]
        service = ServiceSettings(poll_seconds=0.05, heartbeat_seconds=0.5, ray_cpus=2)
        before = ray.is_initialized()
        watcher.start()
        JobWorker(store, service, workers="ray", concurrency=2).run(until_idle=True)
        done.set()
        watcher.join()
        assert ray.is_initialized() == before  # a session the worker started ended with it
        assert len(nodes) == 1, nodes
        first, second = finished = [store.get_job(job.id) for job in jobs]
        assert [job.status for job in finished] == [JobStatus.SUCCEEDED] * 2
        assert overlap(first.attempts[0], second.attempts[0])
        for job, each in zip(finished, settings, strict=True):
            assert as_run(store, job) == alone(each), job.id
        (registered,) = store.list_workers()  # the registry saw the cluster it started
        assert (registered.workers, registered.ray_cpus, registered.concurrency) == ("ray", 2, 2)
        assert registered.jobs_finished == 2 and registered.stopped_at is not None
    finally:
        done.set()
        store.close()
