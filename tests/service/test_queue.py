"""The queue: the retry strategy, the state machine, and concurrent claiming (never the same
job twice), on SQLite and PostgreSQL."""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

import pytest

from service.queue import TRANSITIONS, RetryStrategy, can_move, death_streak, failure_streak
from service.records import AttemptOutcome, JobStatus
from service.store import IllegalTransitionError, Store
from worker.settings import EvolutionSettings

NOW = datetime(2026, 1, 1, tzinfo=UTC)


def test_retry_strategy_waits_and_gives_up() -> None:
    strategy = RetryStrategy(max_attempts=4, wait_seconds=5, backoff=2)
    assert [strategy.retry_at(n, NOW) for n in (1, 2, 3)] == [
        NOW + timedelta(seconds=5),
        NOW + timedelta(seconds=10),
        NOW + timedelta(seconds=20),
    ]
    assert strategy.retry_at(4, NOW) is None
    assert strategy.retry_at(9, NOW) is None
    assert RetryStrategy().retry_at(1, NOW) == NOW  # no wait by default
    assert RetryStrategy(max_attempts=1).retry_at(1, NOW) is None


@pytest.mark.parametrize(
    "bad", [{"max_attempts": 0}, {"wait_seconds": -1}, {"backoff": 0.5}, {"max_worker_deaths": 0}]
)
def test_retry_strategy_refuses_bad_values(bad: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        RetryStrategy(**bad)  # type: ignore[arg-type]


@dataclass(frozen=True)
class Attempt:
    outcome: AttemptOutcome
    start_generation: int = 0
    end_generation: int | None = 0


def test_deaths_and_failures_are_counted_apart() -> None:
    """A dead worker's attempt counts only towards the poison bound, an error only towards
    max_attempts; neither breaks the other's streak, progress breaks both."""
    died, failed = Attempt(AttemptOutcome.LEASE_EXPIRED), Attempt(AttemptOutcome.FAILED)
    moved = Attempt(AttemptOutcome.LEASE_EXPIRED, 0, 1)
    released = Attempt(AttemptOutcome.RELEASED)
    attempts = [failed, died, moved, died, failed, released, died, failed]
    assert (failure_streak(attempts), death_streak(attempts)) == (2, 2)
    assert (failure_streak([*attempts, moved]), death_streak([*attempts, moved])) == (0, 0)
    strategy = RetryStrategy(max_attempts=1, max_worker_deaths=3)
    assert not strategy.gives_up_after_deaths(2) and strategy.gives_up_after_deaths(3)
    assert RetryStrategy().max_worker_deaths > RetryStrategy().max_attempts


def test_state_machine() -> None:
    assert can_move(JobStatus.QUEUED, JobStatus.RUNNING)
    assert can_move(JobStatus.RUNNING, JobStatus.QUEUED)  # a lease expired or was released
    assert not can_move(JobStatus.QUEUED, JobStatus.SUCCEEDED)
    for final in (JobStatus.SUCCEEDED, JobStatus.FAILED, JobStatus.CANCELLED):
        assert final.finished
        assert not any(can_move(final, target) for target in JobStatus)


def test_concurrent_claims_never_share_a_job(
    make_store: Callable[..., Store], small_settings: Callable[..., EvolutionSettings]
) -> None:
    """Four threads, each with its own engine, claim from 40 jobs until none is left."""
    submitter = make_store()
    ids = {submitter.create_job(small_settings(), priority=i % 3)[0].id for i in range(40)}
    stores = [make_store() for _ in range(4)]
    claimed: list[list[str]] = [[] for _ in stores]
    start = threading.Barrier(len(stores))
    errors: list[BaseException] = []

    def claim_all(index: int) -> None:
        try:
            start.wait()
            while (claim := stores[index].claim_next_job(f"w{index}", 60)) is not None:
                claimed[index].append(claim.job.id)
        except BaseException as exc:  # reported below
            errors.append(exc)

    threads = [threading.Thread(target=claim_all, args=(i,)) for i in range(len(stores))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=120)
    assert not errors
    every = [job_id for ids_of_one in claimed for job_id in ids_of_one]
    assert len(every) == len(set(every)) == 40
    assert set(every) == ids
    for job_id in ids:
        job = submitter.get_job(job_id)
        assert job.status == JobStatus.RUNNING and len(job.attempts) == 1
        owner = next(i for i, mine in enumerate(claimed) if job_id in mine)
        assert job.attempts[0].worker_id == f"w{owner}"


def test_the_store_enforces_the_state_machine(
    store: Store, small_settings: Callable[..., EvolutionSettings], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each change of status in the store asks TRANSITIONS: with a transition taken out of it,
    the write that would make it is refused and changes nothing."""
    queued, running = (store.create_job(small_settings())[0] for _ in range(2))
    claim = store.claim_next_job("w", 60)
    assert claim is not None and claim.job.id == queued.id
    narrower = {
        JobStatus.QUEUED: frozenset({JobStatus.RUNNING}),
        JobStatus.RUNNING: frozenset({JobStatus.QUEUED, JobStatus.FAILED}),
    }
    for source, targets in narrower.items():
        monkeypatch.setitem(TRANSITIONS, source, targets)
    with pytest.raises(IllegalTransitionError):
        store.finish(claim)  # running -> succeeded
    with pytest.raises(IllegalTransitionError):
        store.request_cancel(running.id)  # queued -> cancelled
    after = store.get_job(queued.id)
    assert after.status == JobStatus.RUNNING and after.attempts[0].ended_at is None
    assert store.get_job(running.id).status == JobStatus.QUEUED
    monkeypatch.setitem(TRANSITIONS, JobStatus.QUEUED, frozenset())
    with pytest.raises(IllegalTransitionError):
        store.claim_next_job("w2", 60)  # queued -> running
    assert store.get_job(running.id).attempts == ()
    monkeypatch.undo()
    assert store.finish(claim).status == JobStatus.SUCCEEDED
