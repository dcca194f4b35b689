"""The job worker in-process: a run equals an uninterrupted ``evolve``, resumes after a lost
lease, cancels and stops between generations, retries and fails."""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import nullcontext

import numpy as np
from service_helpers import Clock, FakeEvaluator

from service.jobworker import JobWorker
from service.records import AttemptOutcome, JobStatus
from service.settings import ServiceSettings
from service.store import Store
from worker.fitness import Fitness
from worker.ga import evolve, initial_state, step
from worker.run import evaluator_for
from worker.settings import EvolutionSettings

Settings = Callable[..., EvolutionSettings]
SERVICE = ServiceSettings(lease_seconds=30, heartbeat_seconds=0.05, poll_seconds=0.01)


class Hooked(FakeEvaluator):
    """The fake evaluator that calls ``hook(n)`` before its n-th evaluation (n from 1)."""

    def __init__(self, hook: Callable[[int], None]) -> None:
        self.hook, self.calls = hook, 0

    def evaluate(self, genomes: np.ndarray) -> Fitness:
        self.calls += 1
        self.hook(self.calls)
        return super().evaluate(genomes)


def make_worker(store: Store, evaluator: object, worker_id: str = "w") -> JobWorker:
    return JobWorker(
        store, SERVICE, worker_id=worker_id, evaluators=lambda s, w, c: nullcontext(evaluator)
    )


def test_a_job_runs_like_evolve(store: Store, small_settings: Settings) -> None:
    settings = small_settings(generations=3)
    job = store.create_job(settings)[0]
    JobWorker(store, SERVICE, workers="local").run(until_idle=True)
    done = store.get_job(job.id)
    assert done.status == JobStatus.SUCCEEDED and done.generations_done == 3
    with evaluator_for(settings, "local") as evaluator:
        expected = evolve(settings, evaluator)
    assert store.latest_checkpoint(job.id) == expected
    assert [g.generation for g in store.generations(job.id)] == [0, 1, 2]
    assert done.best is not None and expected.best is not None
    assert done.best.genome == expected.best.genome.tolist()


def test_a_job_resumes_after_a_lost_lease(
    store: Store, clock: Clock, small_settings: Settings, fake_evaluator: FakeEvaluator
) -> None:
    settings = small_settings(generations=4)
    job = store.create_job(settings)[0]
    crashed = store.claim_next_job("crashed", 30)
    assert crashed is not None
    state = initial_state(settings)
    for _ in range(2):
        state = step(state, settings, fake_evaluator)
        store.record_generation(crashed, settings, state, 30)
    clock.advance(31)  # the crashed worker stopped heart-beating
    make_worker(store, fake_evaluator).run(until_idle=True)
    done = store.get_job(job.id)
    assert done.status == JobStatus.SUCCEEDED
    assert [a.outcome for a in done.attempts] == [
        AttemptOutcome.LEASE_EXPIRED,
        AttemptOutcome.SUCCEEDED,
    ]
    assert [(g.generation, g.attempt) for g in store.generations(job.id)] == [
        (0, 1),
        (1, 1),
        (2, 2),
        (3, 2),
    ]
    assert store.latest_checkpoint(job.id) == evolve(settings, FakeEvaluator())


def test_cancel_takes_effect_between_generations(store: Store, small_settings: Settings) -> None:
    job = store.create_job(small_settings(generations=5))[0]
    evaluator = Hooked(lambda n: n == 2 and store.request_cancel(job.id) and None)
    make_worker(store, evaluator).run(until_idle=True)
    done = store.get_job(job.id)
    assert done.status == JobStatus.CANCELLED and done.generations_done == 2
    assert done.attempts[0].outcome == AttemptOutcome.CANCELLED
    assert evaluator.calls == 2


def test_stop_gives_the_job_back_at_its_checkpoint(store: Store, small_settings: Settings) -> None:
    settings = small_settings(generations=4)
    job = store.create_job(settings)[0]
    first = make_worker(store, None, "first")
    first.evaluators = lambda s, w, c: nullcontext(Hooked(lambda n: n == 2 and first.stop.set()))
    first.run()
    assert store.get_job(job.id).status == JobStatus.QUEUED
    assert store.get_job(job.id).generations_done == 2
    make_worker(store, FakeEvaluator(), "second").run(until_idle=True)
    done = store.get_job(job.id)
    assert done.status == JobStatus.SUCCEEDED
    assert [a.outcome for a in done.attempts] == [
        AttemptOutcome.RELEASED,
        AttemptOutcome.SUCCEEDED,
    ]
    assert [g.generation for g in store.generations(job.id)] == [0, 1, 2, 3]
    assert store.latest_checkpoint(job.id) == evolve(settings, FakeEvaluator())


def test_errors_are_retried_then_fail(
    make_store: Callable[..., Store], small_settings: Settings
) -> None:
    store = make_store(max_attempts=2)
    job = store.create_job(small_settings())[0]

    def explode(n: int) -> None:
        raise RuntimeError(f"kernel exploded ({n})")

    make_worker(store, Hooked(explode)).run(until_idle=True)
    done = store.get_job(job.id)
    assert done.status == JobStatus.FAILED
    assert [a.outcome for a in done.attempts] == [AttemptOutcome.FAILED] * 2
    assert done.error is not None and "RuntimeError: kernel exploded (2)" in done.error


def test_the_heartbeat_keeps_a_slow_job(
    make_store: Callable[..., Store], small_settings: Settings
) -> None:
    """Real time: generations slower than the lease survive because of the heartbeat."""
    store, lease = Store(make_store().engine), 0.3  # the database's clock, not shifted
    job = store.create_job(small_settings(generations=2))[0]
    service = ServiceSettings(lease_seconds=lease, heartbeat_seconds=lease / 6, poll_seconds=0.01)
    worker = JobWorker(
        store,
        service,
        evaluators=lambda s, w, c: nullcontext(Hooked(lambda n: time.sleep(lease * 2))),
    )
    worker.run(until_idle=True)
    done = store.get_job(job.id)
    assert done.status == JobStatus.SUCCEEDED and len(done.attempts) == 1
