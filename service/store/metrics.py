"""What ``GET /metrics`` reads from the database (:mod:`service.metrics` exposes it): the jobs
by kind and status with their attempts, the generations' timings, the workers alive.

Everything is counted from the rows, so the figures are exact and the same whichever API
process answers, however many workers wrote them:

- jobs by kind and status, and per kind the attempts (``attempts`` rows: every claim) and the
  attempts after a job's first (``number > 1``): one query (jobs joined with their attempts
  counted per job);
- the histograms of the generations' wall time (``generations.seconds``) and kernel throughput
  (``lanes / seconds``, over the generations that ran lanes): one query of cumulative bucket
  counts (``seconds <= bound`` summed per bound), their count and sum; rows from before
  revision 0006 (NULL) are not in them;
- the workers alive, by the registry's own definition (:meth:`list_workers`, its
  :func:`~service.store.workers.worker_of`: not stopped, heard from within its lease, on the
  database's clock), a transaction of its own.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from sqlalchemy import ColumnElement, Float, and_, case, cast, func, select
from sqlalchemy.orm import Session

from service.choices import JobStatus, Liveness
from service.models import AttemptRow, GenerationRow, JobRow
from service.store.workers import WorkersMixin


@dataclass(frozen=True)
class Histogram:
    """Observations in cumulative buckets: ``buckets[i]`` observations ≤ ``bounds[i]``;
    ``count`` of them in all (the +Inf bucket), ``total`` their sum."""

    bounds: tuple[float, ...]
    buckets: tuple[int, ...]
    count: int
    total: float


@dataclass(frozen=True)
class KindCounts:
    """A job kind's figures: jobs by status, attempts (claims) and attempts after the first."""

    jobs: dict[JobStatus, int]
    attempts: int
    retries: int


@dataclass(frozen=True)
class MetricsSnapshot:
    """The database's figures at one instant (see the module): per kind (every registered one,
    zeros included), the two generation histograms, the workers alive."""

    kinds: dict[str, KindCounts]
    generation_seconds: Histogram
    lanes_per_second: Histogram
    workers_alive: int


class MetricsMixin(WorkersMixin):
    """The figures of ``GET /metrics`` (the workers' from the registry it extends)."""

    def metrics_snapshot(
        self, seconds_bounds: Sequence[float], rate_bounds: Sequence[float]
    ) -> MetricsSnapshot:
        """The jobs and generations as of now (two queries, one transaction) and the workers
        alive (the registry's read); the histograms in buckets up to ``seconds_bounds``
        (seconds) and ``rate_bounds`` (lanes per second), each increasing."""
        with self._reading() as tx:
            kinds = _kind_counts(tx, list(self.kinds))
            seconds, rate = _generation_histograms(tx, tuple(seconds_bounds), tuple(rate_bounds))
        return MetricsSnapshot(kinds, seconds, rate, self._workers_alive())

    def _workers_alive(self) -> int:
        """The registry's workers alive now, by its own definition (:func:`worker_of`)."""
        listed = self.list_workers(gone_within_seconds=0)
        return sum(1 for worker in listed if worker.state == Liveness.ALIVE)


def _kind_counts(tx: Session, names: list[str]) -> dict[str, KindCounts]:
    """Jobs by kind and status with their attempts: one grouped query."""
    per_job = (
        select(
            AttemptRow.job_id,
            func.count().label("attempts"),
            func.sum(case((AttemptRow.number > 1, 1), else_=0)).label("retries"),
        )
        .group_by(AttemptRow.job_id)
        .subquery()
    )
    rows = tx.execute(
        select(
            JobRow.kind,
            JobRow.status,
            func.count(),
            func.coalesce(func.sum(per_job.c.attempts), 0),
            func.coalesce(func.sum(per_job.c.retries), 0),
        )
        .outerjoin(per_job, per_job.c.job_id == JobRow.id)
        .group_by(JobRow.kind, JobRow.status)
    )
    jobs = {name: dict.fromkeys(JobStatus, 0) for name in names}
    attempts = dict.fromkeys(names, 0)
    retries = dict.fromkeys(names, 0)
    for kind, status, count, tried, retried in rows:
        jobs.setdefault(kind, dict.fromkeys(JobStatus, 0))[JobStatus(status)] = int(count)
        attempts[kind] = attempts.get(kind, 0) + int(tried)
        retries[kind] = retries.get(kind, 0) + int(retried)
    return {kind: KindCounts(jobs[kind], attempts[kind], retries[kind]) for kind in jobs}


def _generation_histograms(
    tx: Session, seconds_bounds: tuple[float, ...], rate_bounds: tuple[float, ...]
) -> tuple[Histogram, Histogram]:
    """Both histograms of the generations' timings in one query: count, sum and the cumulative
    bucket counts of each."""
    seconds = GenerationRow.seconds
    timed = seconds.is_not(None)
    ran = and_(timed, GenerationRow.lanes > 0, seconds > 0)  # a rate: lanes ran, time passed
    rate = cast(GenerationRow.lanes, Float) / seconds

    def counted(condition: ColumnElement[bool]) -> ColumnElement[int]:
        return func.coalesce(func.sum(case((condition, 1), else_=0)), 0)

    columns: list[ColumnElement[Any]] = [
        counted(timed),
        func.coalesce(func.sum(seconds), 0.0),
        *(counted(and_(timed, seconds <= bound)) for bound in seconds_bounds),
        counted(ran),
        func.coalesce(func.sum(case((ran, rate), else_=0.0)), 0.0),
        *(counted(and_(ran, rate <= bound)) for bound in rate_bounds),
    ]
    row = tx.execute(select(*columns)).one()
    n = len(seconds_bounds)
    return _histogram(seconds_bounds, row[: n + 2]), _histogram(rate_bounds, row[n + 2 :])


def _histogram(bounds: tuple[float, ...], values: Sequence[Any]) -> Histogram:
    count, total, *buckets = values
    return Histogram(bounds, tuple(int(b) for b in buckets), int(count), float(total))
