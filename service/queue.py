"""The queue's rules that need no database: the retry strategy and the job-state machine.

Claiming, leases and heartbeats are SQL and live in :mod:`service.store`; what happens to a
job after a failed attempt (an error, or a lease that expired) is decided here, as in
procrastinate's ``RetryStrategy``: run it again after a wait, until ``max_attempts`` attempts
in a row failed without progress. An attempt that recorded a new generation made progress: it
is not held against the job (however it ended), so a job that keeps moving is never given up.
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


def failure_streak(attempts: Iterable[AttemptLike]) -> int:
    """Failed attempts without progress since the last attempt that made progress (attempts
    oldest first). Attempts given back on shutdown or cancelled neither count nor break it."""
    streak = 0
    for attempt in attempts:
        if progressed(attempt):
            streak = 0
        elif attempt.outcome in FAILURES:
            streak += 1
    return streak


@dataclass(frozen=True)
class RetryStrategy:
    """Run a job again after a failed attempt, until ``max_attempts`` attempts in a row failed
    without progress (:func:`failure_streak`).

    After the n-th such failure the job waits ``wait_seconds · backoff**(n-1)`` before it may
    be claimed again (no wait by default); after a failed attempt that made progress it may run
    again at once. Attempts a worker gave back on shutdown are not failures.
    """

    max_attempts: int = 3
    wait_seconds: float = 0.0
    backoff: float = 2.0

    def __post_init__(self) -> None:
        if self.max_attempts < 1:
            raise ValueError(f"max_attempts must be >= 1, got {self.max_attempts}")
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
