"""The queue in SQL: atomic claiming, fenced heartbeats, the end of an attempt and the
requeueing of expired leases (the retry rules are :mod:`service.queue`'s). Of a job's kind it
knows only its handler (:mod:`service.store.kinds`): how far the job got, and where a result
goes."""

from __future__ import annotations

from collections.abc import Callable, Collection
from datetime import datetime, timedelta
from typing import Any

from sqlalchemy import ColumnElement, func, select, update
from sqlalchemy.orm import Session

from service.models import AttemptRow, JobRow
from service.queue import LOST, death_streak, failure_streak
from service.records import AttemptOutcome, Claim, Job, JobStatus
from service.store.base import LeaseLostError, StoreBase, fenced, move, moving, rowcount


class LeasesMixin(StoreBase):
    """Claims and everything a worker writes while it holds one."""

    def claim_next_job(self, worker_id: str, lease_seconds: float) -> Claim | None:
        """Take the next queued job (highest priority, then oldest) for ``worker_id``."""
        with self._writing() as tx:
            now = self._now(tx)
            for _ in range(10):
                row = tx.scalar(
                    select(JobRow)
                    .where(JobRow.status == JobStatus.QUEUED, JobRow.not_before <= now)
                    .order_by(JobRow.priority.desc(), JobRow.seq)
                    .limit(1)
                    .with_for_update(skip_locked=True)
                )
                if row is None:
                    return None
                number = row.attempts + 1
                taken = tx.execute(
                    update(JobRow)
                    .where(JobRow.id == row.id, moving(JobStatus.QUEUED, JobStatus.RUNNING))
                    .where(JobRow.attempts == row.attempts)
                    .values(
                        status=JobStatus.RUNNING,
                        attempts=number,
                        worker_id=worker_id,
                        lease_expires_at=now + timedelta(seconds=lease_seconds),
                        started_at=func.coalesce(JobRow.started_at, now),
                        updated_at=now,
                    )
                    .execution_options(synchronize_session=False)
                )
                if rowcount(taken) != 1:
                    continue  # taken by another worker between the select and the update
                tx.add(
                    AttemptRow(
                        job_id=row.id,
                        number=number,
                        worker_id=worker_id,
                        outcome=AttemptOutcome.RUNNING,
                        started_at=now,
                        start_generation=self._progress(tx, row),
                    )
                )
                tx.flush()
                return Claim(self._job(tx, row.id), number, worker_id, claimed_at=now)
        return None

    def heartbeat(self, claim: Claim, lease_seconds: float) -> bool:
        """Extend the claim's lease; False when the claim was lost."""
        with self._writing() as tx:
            now = self._now(tx)
            result = tx.execute(
                fenced(claim)
                .values(lease_expires_at=now + timedelta(seconds=lease_seconds), updated_at=now)
                .execution_options(synchronize_session=False)
            )
            return rowcount(result) == 1

    def cancel_requested(self, claim: Claim) -> bool:
        """Whether cancellation of the claim's job was requested (a read: the running job's
        check between kernel calls asks this every second or so)."""
        with self._reading() as tx:
            asked = tx.scalar(select(JobRow.cancel_requested).where(JobRow.id == claim.job.id))
            return bool(asked)

    def finish(self, claim: Claim, result: dict[str, Any] | None = None) -> Job:
        """The claim's run is complete: the job succeeded, with ``result`` (JSON-ready)."""
        return self._end(claim, JobStatus.SUCCEEDED, AttemptOutcome.SUCCEEDED, result=result)

    def cancel_running(self, claim: Claim) -> Job:
        """The worker stopped the job because cancellation was requested."""
        return self._end(claim, JobStatus.CANCELLED, AttemptOutcome.CANCELLED)

    def release(self, claim: Claim) -> Job:
        """The worker shuts down: the job goes back to the queue at its last checkpoint
        (cancelled instead, when that was requested); this attempt is not a failure."""
        return self._end(claim, JobStatus.QUEUED, AttemptOutcome.RELEASED)

    def fail(self, claim: Claim, error: str) -> Job:
        """The run raised ``error``: retried or failed by the retry strategy."""
        return self._end(claim, JobStatus.FAILED, AttemptOutcome.FAILED, error)

    def _end(
        self,
        claim: Claim,
        status: JobStatus,
        outcome: AttemptOutcome,
        error: str | None = None,
        *,
        result: dict[str, Any] | None = None,
    ) -> Job:
        with self._writing() as tx:
            now = self._now(tx)
            row = tx.scalar(
                select(JobRow)
                .where(
                    JobRow.id == claim.job.id,
                    JobRow.status == JobStatus.RUNNING,
                    JobRow.attempts == claim.attempt,
                    JobRow.worker_id == claim.worker_id,
                )
                .with_for_update()
            )
            if row is None:
                raise LeaseLostError(f"job {claim.job.id}: attempt {claim.attempt} is not current")
            if status == JobStatus.SUCCEEDED and result is not None:
                self.kinds.named(row.kind).table.succeed(tx, row.id, result)
            self._close_attempt(tx, row, outcome, now, error)
            self._settle(tx, row, status, now, error)
            return self._job(tx, row.id)

    def _close_attempt(
        self,
        tx: Session,
        row: JobRow,
        outcome: AttemptOutcome,
        now: datetime,
        error: str | None,
    ) -> None:
        attempt = tx.get(AttemptRow, (row.id, row.attempts))
        assert attempt is not None
        attempt.outcome, attempt.ended_at = outcome, now
        attempt.end_generation, attempt.error = self._progress(tx, row), error
        tx.flush()

    def _settle(
        self, tx: Session, row: JobRow, status: JobStatus, now: datetime, error: str | None
    ) -> None:
        """Move a running job to ``status``; FAILED and QUEUED go through the retry rules
        (:mod:`service.queue`): an attempt that lost its claim (its outcome, recorded before,
        is in ``LOST``) counts against the poison bound, not the failed attempts. A job that
        succeeds loses the error of an earlier attempt (its attempts keep theirs)."""
        if status in (JobStatus.QUEUED, JobStatus.FAILED) and row.cancel_requested:
            status = JobStatus.CANCELLED
        elif status == JobStatus.FAILED:
            status, error = self._retry(tx, row, now, error)
        elif status == JobStatus.QUEUED:
            row.not_before = now
        move(row, status)
        row.worker_id, row.lease_expires_at, row.updated_at = None, None, now
        if status == JobStatus.SUCCEEDED:
            row.error = None
        elif error is not None:
            row.error = error
        if status.finished:
            row.finished_at = now

    def _retry(
        self, tx: Session, row: JobRow, now: datetime, error: str | None
    ) -> tuple[JobStatus, str | None]:
        """After an attempt that failed or lost its claim: queued again (with the retry wait
        of a failure) or failed for good; the job's status and error."""
        attempts = list(
            tx.scalars(
                select(AttemptRow).where(AttemptRow.job_id == row.id).order_by(AttemptRow.number)
            )
        )
        if attempts[-1].outcome in LOST:
            deaths = death_streak(attempts)
            if not self.retry.gives_up_after_deaths(deaths):
                row.not_before = now
                return JobStatus.QUEUED, error
            streak = f"its worker died {deaths} times in a row without progress"
            return JobStatus.FAILED, f"gave up after {streak} (a poison job?): {error}"
        failures = failure_streak(attempts)
        retry_at = self.retry.retry_at(failures, now)
        if retry_at is not None:
            row.not_before = retry_at
            return JobStatus.QUEUED, error
        streak = f"{failures} failed attempts in a row without progress"
        return JobStatus.FAILED, f"gave up after {streak}: {error}"

    def requeue_expired_leases(self) -> list[Job]:
        """Give back every running job whose lease expired (its attempt is recorded as
        ``lease_expired``): queued again, or failed by the retry rules, or cancelled when that
        was requested. Returns the jobs as they are now."""
        running = JobRow.status == JobStatus.RUNNING
        with self._reading() as tx:  # idle workers poll: take no write lock for nothing
            expired = JobRow.lease_expires_at < self._now(tx)
            if tx.scalar(select(JobRow.seq).where(running, expired).limit(1)) is None:
                return []
        return self._give_back(None, "the lease of worker {} expired")

    def requeue_orphans(
        self, gone: Callable[[str], bool], *, held: Collection[str] = ()
    ) -> list[Job]:
        """Give back at once every running job whose worker ``gone(worker_id)`` knows has
        ended (e.g. its process on this host is no longer running), as an expired lease would
        be — but for the jobs ``held`` (ids: the caller's own running claims, which a worker
        that runs several jobs at once holds under its one id). Returns the jobs as they are
        now."""
        with self._reading() as tx:
            running = tx.execute(
                select(JobRow.id, JobRow.worker_id).where(JobRow.status == JobStatus.RUNNING)
            ).all()
        orphans = [
            job_id
            for job_id, worker in running
            if worker is not None and job_id not in held and gone(worker)
        ]
        if not orphans:
            return []
        owners = {job_id: str(worker) for job_id, worker in running if job_id in orphans}
        return self._give_back(JobRow.id.in_(orphans), "worker {} is gone", owners=owners)

    def _give_back(
        self,
        where: ColumnElement[bool] | None,
        reason: str,
        *,
        owners: dict[str, str] | None = None,
    ) -> list[Job]:
        """End the current attempt of the running jobs that match ``where`` (None: those
        whose lease expired) as ``lease_expired`` (with ``reason`` naming the worker) and settle
        them by the retry rules. ``owners``: only while each job is still held by this worker."""
        with self._writing() as tx:
            now = self._now(tx)
            if where is None:
                where = JobRow.lease_expires_at < now
            rows = list(
                tx.scalars(
                    select(JobRow)
                    .where(JobRow.status == JobStatus.RUNNING, where)
                    .order_by(JobRow.seq)
                    .with_for_update(skip_locked=True)
                )
            )
            rows = [row for row in rows if owners is None or owners[row.id] == row.worker_id]
            for row in rows:
                error = f"attempt {row.attempts}: " + reason.format(row.worker_id)
                self._close_attempt(tx, row, AttemptOutcome.LEASE_EXPIRED, now, error)
                self._settle(tx, row, JobStatus.FAILED, now, error)
            tx.flush()
            return [self._job(tx, row.id) for row in rows]
