"""The queue's rules that need no database: the retry strategy and the job-state machine.

Claiming, leases and heartbeats are SQL and live in :mod:`service.store`; what happens to a
job after an attempt that failed (its run raised an error) or lost its claim (its worker died:
killed, its host gone, its lease expired) is decided here, as in procrastinate's
``RetryStrategy``. A failed attempt is the job's own fault: it runs again after a wait, until
``max_attempts`` attempts in a row failed without progress. A lost claim is not: the job is
queued again at once and does not count against ``max_attempts``; only a job whose worker died
``max_worker_deaths`` times in a row without progress (a poison job, e.g. one that exhausts the
memory of every host it lands on) is given up. An attempt that recorded a new generation made
progress: it is not held against the job (however it ended), so a job that keeps moving is
never given up.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Protocol

from service.records import FAILURES, AttemptOutcome, JobStatus

#: The transitions a job may make; the store refuses anything else (``IllegalTransitionError``).
TRANSITIONS: dict[JobStatus, frozenset[JobStatus]] = {
    JobStatus.QUEUED: frozenset({JobStatus.RUNNING, JobStatus.CANCELLED}),
    JobStatus.RUNNING: frozenset(
        {JobStatus.QUEUED, JobStatus.SUCCEEDED, JobStatus.FAILED, JobStatus.CANCELLED}
    ),
    JobStatus.SUCCEEDED: frozenset(),
    JobStatus.FAILED: frozenset(),
    JobStatus.CANCELLED: frozenset(),
}


def can_move(source: JobStatus, target: JobStatus) -> bool:
    """Whether a job in ``source`` may move to ``target``."""
    return target in TRANSITIONS[source]


class AttemptLike(Protocol):
    """What the retry rules read of an attempt."""

    @property
    def outcome(self) -> AttemptOutcome: ...
    @property
    def start_generation(self) -> int: ...
    @property
    def end_generation(self) -> int | None: ...


def progressed(attempt: AttemptLike) -> bool:
    """Whether the attempt recorded at least one new generation."""
    end = attempt.end_generation
    return end is not None and end > attempt.start_generation


#: Outcomes of an attempt whose claim was lost because its worker died (not the job's fault).
LOST = (AttemptOutcome.LEASE_EXPIRED,)


def failure_streak(attempts: Iterable[AttemptLike]) -> int:
    """Failed attempts (:data:`service.records.FAILURES`: the run raised an error) without
    progress since the last attempt that made progress (attempts oldest first). Lost claims,
    attempts given back on shutdown and cancelled ones neither count nor break it."""
    return _streak(attempts, FAILURES)


def death_streak(attempts: Iterable[AttemptLike]) -> int:
    """Lost claims (:data:`LOST`: the worker died) without progress since the last attempt
    that made progress (attempts oldest first); other attempts neither count nor break it."""
    return _streak(attempts, LOST)


def _streak(attempts: Iterable[AttemptLike], outcomes: tuple[AttemptOutcome, ...]) -> int:
    streak = 0
    for attempt in attempts:
        if progressed(attempt):
            streak = 0
        elif attempt.outcome in outcomes:
            streak += 1
    return streak


@dataclass(frozen=True)
class RetryStrategy:
    """Run a job again after a failed attempt, until ``max_attempts`` attempts in a row failed
    without progress (:func:`failure_streak`); after a lost claim, until its worker died
    ``max_worker_deaths`` times in a row without progress (:func:`death_streak`).

    After the n-th such failure the job waits ``wait_seconds · backoff**(n-1)`` before it may
    be claimed again (no wait by default); after a failed attempt that made progress, or a lost
    claim, it may run again at once. Attempts a worker gave back on shutdown are not failures.
    """

    max_attempts: int = 3
    wait_seconds: float = 0.0
    backoff: float = 2.0
    max_worker_deaths: int = 10

    def __post_init__(self) -> None:
        if self.max_attempts < 1 or self.max_worker_deaths < 1:
            raise ValueError(
                "max_attempts and max_worker_deaths must be >= 1, got "
                f"{self.max_attempts} and {self.max_worker_deaths}"
            )
        if self.wait_seconds < 0 or self.backoff < 1:
            raise ValueError("wait_seconds must be >= 0 and backoff >= 1")

    def retry_at(self, failures: int, now: datetime) -> datetime | None:
        """When the job may run again after ``failures`` failed attempts in a row without
        progress (0: the last one made progress), ``now`` being the database's time; None:
        give up."""
        if failures < 0:
            raise ValueError(f"failures must be >= 0, got {failures}")
        if failures == 0:
            return now
        if failures >= self.max_attempts:
            return None
        return now + timedelta(seconds=self.wait_seconds * self.backoff ** (failures - 1))

    def gives_up_after_deaths(self, deaths: int) -> bool:
        """Whether a job whose worker died ``deaths`` times in a row without progress is a
        poison job, given up (else it may run again at once)."""
        return deaths >= self.max_worker_deaths
