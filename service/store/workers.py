"""The workers registry: one row per job worker process (``workers``), written by the worker
(:mod:`service.registry`) and read by operators (``GET /v1/workers``, ``slipevo workers``).

Nothing of the queue reads it: claiming, heartbeats of claims and requeueing know only the
``jobs`` table, so a registry write that fails never fails a job.

Every time is the database's clock (:meth:`~service.store.base.StoreBase._now`), as for leases:
a worker is alive while it has not stopped and ``heartbeat_at + lease_seconds`` is not past the
database's now; it is gone at ``stopped_at`` (a clean stop) or at ``heartbeat_at +
lease_seconds`` (killed, its host gone, its database unreachable for a lease).

The counts (``jobs_finished``, ``jobs_failed``) and the jobs held are written as the worker
knows them, whole, by every heartbeat: a write that failed loses nothing the next one does not
carry.
"""

from __future__ import annotations

from collections.abc import Collection
from datetime import datetime, timedelta

from sqlalchemy import and_, func, or_, select, update
from sqlalchemy.orm import Session

from service.choices import GONE_WITHIN_SECONDS
from service.models import WorkerRow
from service.records import Liveness, WorkerRecord
from service.store.base import StoreBase, rowcount
from service.store.convert import record_of


class WorkersMixin(StoreBase):
    """The registry of job workers: register, beat, stop, list."""

    def register_worker(
        self,
        worker_id: str,
        *,
        host: str,
        pid: int,
        version: str,
        concurrency: int,
        workers: str,
        lease_seconds: float,
        ray_cpus: float | None = None,
    ) -> WorkerRecord:
        """Record that the worker ``worker_id`` starts now (a new row, or a fresh start of the
        row of an earlier process with that id: ``--worker-id`` keeps one across restarts)."""
        with self._writing() as tx:
            now = self._now(tx)
            row = tx.get(WorkerRow, worker_id) or WorkerRow(id=worker_id)
            row.host, row.pid, row.version = host, pid, version
            row.concurrency, row.workers, row.ray_cpus = concurrency, workers, ray_cpus
            row.lease_seconds, row.started_at, row.heartbeat_at = lease_seconds, now, now
            row.stopped_at, row.jobs, row.jobs_finished, row.jobs_failed = None, [], 0, 0
            tx.add(row)
            tx.flush()
            return worker_of(row, now)

    def beat_worker(
        self,
        worker_id: str,
        *,
        jobs: Collection[str],
        jobs_finished: int,
        jobs_failed: int,
        ray_cpus: float | None = None,
        stopped: bool = False,
    ) -> bool:
        """The worker is alive now, holds ``jobs`` (ids) and has counted so far what it
        says; ``stopped``: it stops cleanly now (and holds no job). False when it has no row
        (not registered, or its row was deleted): the caller registers again."""
        with self._writing() as tx:
            now = self._now(tx)
            values = {
                "heartbeat_at": now,
                "jobs": [] if stopped else sorted(jobs),
                "jobs_finished": jobs_finished,
                "jobs_failed": jobs_failed,
            }
            if ray_cpus is not None:
                values["ray_cpus"] = ray_cpus
            if stopped:
                values["stopped_at"] = now
            done = tx.execute(
                update(WorkerRow)
                .where(WorkerRow.id == worker_id)
                .values(**values)
                .execution_options(synchronize_session=False)
            )
            return rowcount(done) == 1

    def list_workers(self, gone_within_seconds: float = GONE_WITHIN_SECONDS) -> list[WorkerRecord]:
        """Every alive worker and those gone within the last ``gone_within_seconds`` (0: the
        alive ones only, and those gone this instant), as of the database's now: the alive ones
        first (oldest start first), then the gone ones (latest gone first)."""
        with self._reading() as tx:
            now = self._now(tx)
            cutoff = now - timedelta(seconds=max(gone_within_seconds, 0.0))
            rows = self._recent(tx, cutoff)
        records = [worker_of(row, now) for row in rows]
        alive = [w for w in records if w.state == Liveness.ALIVE]
        gone = [w for w in records if w.gone_at is not None and w.gone_at >= cutoff]
        alive.sort(key=lambda w: (w.started_at, w.id))
        gone.sort(key=lambda w: (w.gone_at, w.id), reverse=True)
        return alive + gone

    def _recent(self, tx: Session, cutoff: datetime) -> list[WorkerRow]:
        """The rows that may be alive or gone since ``cutoff``: stopped since, or not stopped
        and heard from within the longest lease before it (the exact test is
        :func:`worker_of`'s)."""
        longest = tx.scalar(select(func.max(WorkerRow.lease_seconds))) or 0.0
        heard = cutoff - timedelta(seconds=float(longest))
        return list(
            tx.scalars(
                select(WorkerRow).where(
                    or_(
                        WorkerRow.stopped_at >= cutoff,
                        and_(WorkerRow.stopped_at.is_(None), WorkerRow.heartbeat_at >= heard),
                    )
                )
            )
        )


def worker_of(row: WorkerRow, now: datetime) -> WorkerRecord:
    """The record of the registry's ``row`` as of the database's ``now``."""
    gone_at = row.stopped_at
    if gone_at is None:
        expires = row.heartbeat_at + timedelta(seconds=row.lease_seconds)
        gone_at = None if expires >= now else expires
    state = Liveness.ALIVE if gone_at is None else Liveness.GONE
    return record_of(WorkerRecord, row, state=state, gone_at=gone_at)
