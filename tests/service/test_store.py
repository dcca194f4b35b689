"""The store: jobs, idempotency, claiming order, generations in one transaction, leases,
retries, cancellation and the cross-job genome query — on SQLite and PostgreSQL."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from service_helpers import Clock, FakeEvaluator
from sqlalchemy import text

from service.records import AttemptOutcome, JobStatus
from service.store import (
    IdempotencyConflictError,
    JobFinishedError,
    JobNotFoundError,
    LeaseLostError,
    Store,
)
from worker.ga import initial_state, step
from worker.settings import EvolutionSettings
from worker.state import GAState

Settings = Callable[..., EvolutionSettings]
LEASE = 30.0


def states(settings: EvolutionSettings, evaluator: FakeEvaluator, count: int) -> list[GAState]:
    """The states after generations 1 … count of a run."""
    state, out = initial_state(settings), []
    for _ in range(count):
        state = step(state, settings, evaluator)
        out.append(state)
    return out


def test_create_get_and_list(store: Store, small_settings: Settings) -> None:
    first, created = store.create_job(small_settings(), name="a")
    second, _ = store.create_job(small_settings(mode="offline"), priority=5)
    assert created and first.id != second.id
    got = store.get_job(first.id)
    assert got.status == JobStatus.QUEUED and got.name == "a" and got.generations_total == 3
    assert got.settings == small_settings().to_dict()
    assert EvolutionSettings.from_dict(got.settings) == small_settings()
    jobs, count = store.list_jobs()
    assert count == 2 and [j.id for j in jobs] == [second.id, first.id]  # newest first
    assert [j.id for j in store.list_jobs(mode="offline")[0]] == [second.id]
    assert store.list_jobs(status=JobStatus.RUNNING) == ([], 0)
    page, count = store.list_jobs(offset=1, limit=1)
    assert count == 2 and [j.id for j in page] == [first.id]
    with pytest.raises(JobNotFoundError):
        store.get_job("nope")


def test_idempotency_key_returns_the_first_job(store: Store, small_settings: Settings) -> None:
    job, created = store.create_job(small_settings(), idempotency_key="k1", fingerprint="f")
    again, created_again = store.create_job(small_settings(), idempotency_key="k1", fingerprint="f")
    assert created and not created_again and again.id == job.id
    assert store.list_jobs()[1] == 1
    with pytest.raises(IdempotencyConflictError):
        store.create_job(small_settings(seed=1), idempotency_key="k1", fingerprint="other")
    other, created_other = store.create_job(small_settings(), idempotency_key="k2", fingerprint="f")
    assert created_other and other.id != job.id


def test_claim_order_is_priority_then_submission(store: Store, small_settings: Settings) -> None:
    low = store.create_job(small_settings(), priority=0)[0]
    high_old = store.create_job(small_settings(), priority=3)[0]
    high_new = store.create_job(small_settings(), priority=3)[0]
    negative = store.create_job(small_settings(), priority=-1)[0]
    order = []
    while (claim := store.claim_next_job("w", LEASE)) is not None:
        order.append(claim.job.id)
        assert claim.attempt == 1 and claim.job.status == JobStatus.RUNNING
        assert claim.job.attempts[0].outcome == AttemptOutcome.RUNNING
    assert order == [high_old.id, high_new.id, low.id, negative.id]
    assert store.claim_next_job("w", LEASE) is None


def test_record_generation_stores_everything_and_resumes(
    store: Store, small_settings: Settings, fake_evaluator: FakeEvaluator
) -> None:
    settings = small_settings()
    job = store.create_job(settings)[0]
    claim = store.claim_next_job("w", LEASE)
    assert claim is not None and store.latest_checkpoint(job.id) is None
    run = states(settings, fake_evaluator, 2)
    for state in run:
        assert store.record_generation(claim, settings, state, LEASE) is False
    assert store.latest_checkpoint(job.id) == run[-1]
    got = store.get_job(job.id)
    assert got.generations_done == 2
    assert got.best is not None and run[-1].best is not None
    assert got.best.genome == run[-1].best.genome.tolist()
    assert got.best.success_rate == run[-1].best.success_rate
    generations = store.generations(job.id)
    assert [g.generation for g in generations] == [0, 1]
    for stored, expected in zip(generations, run[-1].history, strict=True):
        assert stored.best_genome == expected.best_genome
        assert stored.median_mean_recovery == expected.median_mean_recovery
    distinct = {tuple(g) for s in run for g in s.evaluated.tolist()}  # type: ignore[union-attr]
    genomes = store.best_genomes(criterion="success_rate", limit=1000)
    assert {tuple(g.genome) for g in genomes} == distinct and len(genomes) == len(distinct)


def test_a_generation_is_recorded_once_and_in_order(
    store: Store, small_settings: Settings, fake_evaluator: FakeEvaluator
) -> None:
    settings = small_settings()
    job = store.create_job(settings)[0]
    claim = store.claim_next_job("w", LEASE)
    assert claim is not None
    first, second = states(settings, fake_evaluator, 2)
    with pytest.raises(LeaseLostError):
        store.record_generation(claim, settings, second, LEASE)  # skips generation 0
    store.record_generation(claim, settings, first, LEASE)
    with pytest.raises(LeaseLostError):
        store.record_generation(claim, settings, first, LEASE)  # a duplicate
    assert [g.generation for g in store.generations(job.id)] == [0]
    assert store.latest_checkpoint(job.id) == first


def test_a_failed_record_leaves_nothing_behind(
    store: Store,
    small_settings: Settings,
    fake_evaluator: FakeEvaluator,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    settings = small_settings()
    job = store.create_job(settings)[0]
    claim = store.claim_next_job("w", LEASE)
    assert claim is not None
    first, second = states(settings, fake_evaluator, 2)
    store.record_generation(claim, settings, first, LEASE)

    def broken(*args: object) -> None:
        raise RuntimeError("disk full")

    monkeypatch.setattr(store, "_add_genomes", broken)
    with pytest.raises(RuntimeError):
        store.record_generation(claim, settings, second, LEASE)
    assert store.get_job(job.id).generations_done == 1
    assert [g.generation for g in store.generations(job.id)] == [0]
    assert store.latest_checkpoint(job.id) == first


def test_expired_lease_requeues_and_fences_the_old_worker(
    store: Store, clock: Clock, small_settings: Settings, fake_evaluator: FakeEvaluator
) -> None:
    settings = small_settings()
    job = store.create_job(settings)[0]
    old = store.claim_next_job("old", LEASE)
    assert old is not None
    first, second = states(settings, fake_evaluator, 2)
    store.record_generation(old, settings, first, LEASE)
    clock.advance(LEASE - 1)
    assert store.requeue_expired_leases() == []
    clock.advance(2)
    (requeued,) = store.requeue_expired_leases()
    assert requeued.id == job.id and requeued.status == JobStatus.QUEUED
    assert requeued.attempts[0].outcome == AttemptOutcome.LEASE_EXPIRED
    assert requeued.attempts[0].end_generation == 1
    new = store.claim_next_job("new", LEASE)
    assert new is not None and new.attempt == 2 and new.job.attempts[1].start_generation == 1
    assert store.latest_checkpoint(job.id) == first  # the new worker resumes here
    for stale in (lambda: store.record_generation(old, settings, second, LEASE),
                  lambda: store.finish(old), lambda: store.release(old)):  # fmt: skip
        with pytest.raises(LeaseLostError):
            stale()
    assert store.heartbeat(old, LEASE) is False
    store.record_generation(new, settings, second, LEASE)
    assert store.finish(new).status == JobStatus.SUCCEEDED
    assert [g.attempt for g in store.generations(job.id)] == [1, 2]


def test_heartbeat_keeps_the_lease(store: Store, clock: Clock, small_settings: Settings) -> None:
    store.create_job(small_settings())
    claim = store.claim_next_job("w", LEASE)
    assert claim is not None
    for _ in range(3):
        clock.advance(LEASE * 0.6)
        assert store.heartbeat(claim, LEASE) is True
        assert store.requeue_expired_leases() == []


def test_lease_expiries_are_not_failures_until_the_poison_bound(
    make_store: Callable[..., Store], clock: Clock, small_settings: Settings
) -> None:
    """max_attempts 1: lost leases do not count against it; the third death in a row without
    progress (max_worker_deaths 3) fails the job as a poison job."""
    store = make_store(max_attempts=1, wait_seconds=600, max_worker_deaths=3)
    job = store.create_job(small_settings())[0]
    for number in (1, 2, 3):
        claim = store.claim_next_job(f"w{number}", LEASE)  # at once: no retry wait
        assert claim is not None and claim.attempt == number
        clock.advance(LEASE + 1)
        (after,) = store.requeue_expired_leases()
        assert after.status == (JobStatus.QUEUED if number < 3 else JobStatus.FAILED)
    assert after.finished_at is not None
    assert after.error == (
        "gave up after its worker died 3 times in a row without progress (a poison job?): "
        "attempt 3: the lease of worker w3 expired"
    )
    assert [a.outcome for a in after.attempts] == [AttemptOutcome.LEASE_EXPIRED] * 3
    assert store.claim_next_job("w4", LEASE) is None
    assert store.get_job(job.id).status == JobStatus.FAILED


def test_errors_are_retried_after_the_wait(
    make_store: Callable[..., Store], clock: Clock, small_settings: Settings
) -> None:
    store = make_store(max_attempts=2, wait_seconds=10)
    job = store.create_job(small_settings())[0]
    claim = store.claim_next_job("w", LEASE)
    assert claim is not None
    assert store.fail(claim, "boom").status == JobStatus.QUEUED
    assert store.claim_next_job("w", LEASE) is None  # waiting
    clock.advance(11)
    again = store.claim_next_job("w", LEASE)
    assert again is not None and again.attempt == 2
    failed = store.fail(again, "boom twice")
    assert failed.status == JobStatus.FAILED and "boom twice" in (failed.error or "")
    assert [a.error for a in store.get_job(job.id).attempts] == ["boom", "boom twice"]


def test_released_jobs_are_not_failures(
    make_store: Callable[..., Store], small_settings: Settings
) -> None:
    store = make_store(max_attempts=1)
    job = store.create_job(small_settings())[0]
    for number in (1, 2, 3):
        claim = store.claim_next_job("w", LEASE)
        assert claim is not None and claim.attempt == number
        assert store.release(claim).status == JobStatus.QUEUED
    assert [a.outcome for a in store.get_job(job.id).attempts] == [AttemptOutcome.RELEASED] * 3


def test_cancel(
    store: Store, clock: Clock, small_settings: Settings, fake_evaluator: FakeEvaluator
) -> None:
    settings = small_settings()
    queued = store.create_job(settings)[0]
    running = store.create_job(settings)[0]
    assert store.request_cancel(queued.id).status == JobStatus.CANCELLED
    claim = store.claim_next_job("w", LEASE)
    assert claim is not None and claim.job.id == running.id
    after = store.request_cancel(running.id)
    assert after.status == JobStatus.RUNNING and after.cancel_requested
    (state,) = states(settings, fake_evaluator, 1)
    assert store.record_generation(claim, settings, state, LEASE) is True
    assert store.cancel_running(claim).status == JobStatus.CANCELLED
    for job_id in (queued.id, running.id):
        with pytest.raises(JobFinishedError):
            store.request_cancel(job_id)
    with pytest.raises(JobNotFoundError):
        store.request_cancel("missing")


def test_cancel_requested_and_lease_expired_is_cancelled(
    store: Store, clock: Clock, small_settings: Settings
) -> None:
    job = store.create_job(small_settings())[0]
    assert store.claim_next_job("w", LEASE) is not None
    store.request_cancel(job.id)
    clock.advance(LEASE + 1)
    (after,) = store.requeue_expired_leases()
    assert after.status == JobStatus.CANCELLED


def test_best_genomes_across_jobs(
    store: Store, small_settings: Settings, fake_evaluator: FakeEvaluator
) -> None:
    for mode, seed in (("online", 1), ("online", 2), ("offline", 3)):
        settings = small_settings(mode=mode, seed=seed)
        store.create_job(settings)
        claim = store.claim_next_job("w", LEASE)
        assert claim is not None
        for state in states(settings, fake_evaluator, 2):
            store.record_generation(claim, settings, state, LEASE)
        store.finish(claim)
    online = store.best_genomes(mode="online", criterion="success_rate", limit=1000)
    assert {g.mode for g in online} == {"online"} and len({g.job_id for g in online}) == 2
    pairs = [(-g.success_rate, g.mean_recovery) for g in online]
    assert pairs == sorted(pairs)
    by_recovery = store.best_genomes(criterion="recovery_time", limit=5)
    assert len(by_recovery) == 5
    everything = store.best_genomes(criterion="recovery_time", limit=1000)
    pairs = [(g.mean_recovery, -g.success_rate) for g in everything]
    assert pairs == sorted(pairs) and {g.mode for g in everything} == {"online", "offline"}
    assert np.allclose(
        fake_evaluator.evaluate(np.array([g.genome for g in everything])).success_rate,
        [g.success_rate for g in everything],
    )


def test_a_version_read_survives_a_dropped_connection(
    store: Store, small_settings: Settings, database_url: str
) -> None:
    """PostgreSQL: version reads skip the ping before each checkout; a connection the server
    dropped (a restart, an idle timeout) is noticed by the read, which runs again."""
    if not database_url.startswith("postgresql"):
        pytest.skip("only PostgreSQL drops connections")
    job = store.create_job(small_settings())[0]
    with store._peeker.connect() as connection:  # the pooled connection the next read takes
        pid = connection.execute(text("SELECT pg_backend_pid()")).scalar()
    with store.engine.begin() as admin:
        admin.execute(text("SELECT pg_terminate_backend(:pid)"), {"pid": pid})
    assert store.job_version(job.id).status == JobStatus.QUEUED
