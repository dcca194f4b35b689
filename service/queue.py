"""The queue's rules that need no database: the retry strategy and the job-state machine.

Claiming, leases and heartbeats are SQL and live in :mod:`service.store`; what happens to a
job after a failed attempt (an error, or a lease that expired) is decided here, as in
procrastinate's ``RetryStrategy``: run it again after a wait, up to ``max_attempts`` failures.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timedelta

from service.records import JobStatus

#: The transitions a job may make; anything else is refused by the store.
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


@dataclass(frozen=True)
class RetryStrategy:
    """Run a job again after a failed attempt, at most ``max_attempts`` failed attempts in all.

    The n-th failure waits ``wait_seconds · backoff**(n-1)`` before the job may be claimed
    again (no wait by default). Attempts a worker gave back on shutdown are not failures.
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
        """When the job may run again after its ``failures``-th failure; None: give up."""
        if failures < 1:
            raise ValueError(f"failures must be >= 1, got {failures}")
        if failures >= self.max_attempts:
            return None
        return now + timedelta(seconds=self.wait_seconds * self.backoff ** (failures - 1))
