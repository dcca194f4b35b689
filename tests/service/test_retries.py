"""Crash-proof retries: an attempt that recorded a generation is not a failure, attempts in a
row without progress still fail a job, a succeeded job has no error, and the claims of a worker
that is gone are given back at once (SQLite and PostgreSQL)."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from contextlib import nullcontext

from service_helpers import Clock, FakeEvaluator

from service import identity
from service.jobworker import JobWorker
from service.records import AttemptOutcome, JobStatus
from service.settings import ServiceSettings
from service.store import Store
from worker.ga import initial_state, step
from worker.settings import EvolutionSettings

Settings = Callable[..., EvolutionSettings]
LEASE = 30.0


def crash_after(
    store: Store, clock: Clock, settings: EvolutionSettings, worker: str, generations: int
) -> None:
    """A worker claims the job, records ``generations`` more generations and dies."""
    claim = store.claim_next_job(worker, LEASE)
    assert claim is not None
    state = store.latest_checkpoint(claim.job.id) or initial_state(settings)
    for _ in range(generations):
        state = step(state, settings, FakeEvaluator())
        store.record_generation(claim, settings, state, LEASE)
    clock.advance(LEASE + 1)
    assert [job.id for job in store.requeue_expired_leases()] == [claim.job.id]


def test_progress_is_not_failure(
    make_store: Callable[..., Store], clock: Clock, small_settings: Settings
) -> None:
    """Three crashes with max_attempts 2: each one recorded a generation, so none counts."""
    store = make_store(max_attempts=2, wait_seconds=600)
    settings = small_settings(generations=4)
    job = store.create_job(settings)[0]
    for number in (1, 2, 3):
        crash_after(store, clock, settings, f"w{number}", 1)
        after = store.get_job(job.id)
        assert after.status == JobStatus.QUEUED  # at once: no retry wait after progress
        assert after.error is not None and f"attempt {number}" in after.error
    last = store.claim_next_job("w4", LEASE)
    assert last is not None and last.attempt == 4
    state = store.latest_checkpoint(job.id)
    assert state is not None and state.generation == 3
    store.record_generation(last, settings, step(state, settings, FakeEvaluator()), LEASE)
    done = store.finish(last)
    assert done.status == JobStatus.SUCCEEDED and done.error is None  # the record is clean
    outcomes = [a.outcome for a in done.attempts]
    assert outcomes == [AttemptOutcome.LEASE_EXPIRED] * 3 + [AttemptOutcome.SUCCEEDED]
    assert all(a.error for a in done.attempts[:3])  # the history keeps every error
    assert [g.attempt for g in store.generations(job.id)] == [1, 2, 3, 4]


def test_attempts_in_a_row_without_progress_fail_the_job(
    make_store: Callable[..., Store], clock: Clock, small_settings: Settings
) -> None:
    store = make_store(max_attempts=2)
    settings = small_settings(generations=5)
    job = store.create_job(settings)[0]
    crash_after(store, clock, settings, "a", 2)  # progress
    crash_after(store, clock, settings, "b", 0)  # a dead worker: not a failure
    claim = store.claim_next_job("c", LEASE)
    assert claim is not None
    state = store.latest_checkpoint(job.id)
    assert state is not None
    store.record_generation(claim, settings, step(state, settings, FakeEvaluator()), LEASE)
    assert store.fail(claim, "boom after progress").status == JobStatus.QUEUED  # resets
    crash_after(store, clock, settings, "d", 0)  # a dead worker: not a failure
    assert store.get_job(job.id).status == JobStatus.QUEUED
    claim = store.claim_next_job("e", LEASE)
    assert claim is not None
    assert store.fail(claim, "boom").status == JobStatus.QUEUED  # 1 without progress
    crash_after(store, clock, settings, "f", 0)  # neither counts nor breaks the streak
    claim = store.claim_next_job("g", LEASE)
    assert claim is not None
    failed = store.fail(claim, "boom")  # 2 in a row without progress
    assert failed.status == JobStatus.FAILED
    assert failed.error == "gave up after 2 failed attempts in a row without progress: boom"


def test_the_claims_of_a_gone_worker_are_given_back_at_once(
    store: Store, small_settings: Settings
) -> None:
    settings = small_settings()
    gone = store.create_job(settings)[0]
    alive = store.create_job(settings)[0]
    assert store.claim_next_job("dead-one", LEASE) is not None
    assert store.claim_next_job("live-one", LEASE) is not None
    assert store.requeue_orphans(lambda holder: False) == []
    (requeued,) = store.requeue_orphans(lambda holder: holder == "dead-one")
    assert requeued.id == gone.id and requeued.status == JobStatus.QUEUED  # no clock advance
    assert requeued.attempts[0].outcome == AttemptOutcome.LEASE_EXPIRED
    assert "worker dead-one is gone" in (requeued.attempts[0].error or "")
    assert store.get_job(alive.id).status == JobStatus.RUNNING


def test_a_dead_process_of_this_host_is_gone() -> None:
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        holder = identity.worker_id(child.pid)
        me = identity.worker_id()
        assert not identity.is_gone(holder, me)  # alive
    finally:
        child.kill()
        child.wait()
    assert identity.is_gone(holder, me)
    assert not identity.is_gone(holder.replace(holder.split(":")[0], "another-host", 1), me)
    assert not identity.is_gone("w1", me)  # an explicit id of another worker: the lease decides
    assert identity.is_gone(me, me)  # its own id, from before a restart
    assert me != identity.worker_id()  # two workers of one process differ


def test_a_restarted_worker_with_its_own_id_resumes_at_once(
    store: Store, small_settings: Settings
) -> None:
    """No clock advance: the lease is still valid when the restarted worker looks for work."""
    settings = small_settings(generations=3)
    job = store.create_job(settings)[0]
    claim = store.claim_next_job("node-7", LEASE)
    assert claim is not None
    store.record_generation(
        claim, settings, step(initial_state(settings), settings, FakeEvaluator()), LEASE
    )
    service = ServiceSettings(lease_seconds=LEASE, heartbeat_seconds=5, poll_seconds=0.01)
    worker = JobWorker(
        store,
        service,
        worker_id="node-7",
        workers="local",
        evaluators=lambda s, w, c: nullcontext(FakeEvaluator()),
    )
    worker.run(until_idle=True)
    done = store.get_job(job.id)
    assert done.status == JobStatus.SUCCEEDED and done.error is None
    assert [a.outcome for a in done.attempts] == [
        AttemptOutcome.LEASE_EXPIRED,
        AttemptOutcome.SUCCEEDED,
    ]
    assert done.attempts[1].start_generation == 1
