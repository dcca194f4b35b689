"""Jobs: submission (with idempotency keys), reading, listing and cancellation requests."""

from __future__ import annotations

from collections.abc import Collection
from datetime import datetime
from functools import cached_property

from sqlalchemy import ColumnElement, Executable, bindparam, case, func, or_, select
from sqlalchemy.exc import IntegrityError

from service.models import IdempotencyKeyRow, JobRow
from service.records import Job, JobStatus, JobVersion
from service.store.base import (
    IdempotencyConflictError,
    JobFinishedError,
    JobNotFoundError,
    NotYoursError,
    StoreBase,
    StoreError,
    is_job_id,
    move,
    new_job_id,
)
from service.store.kinds import Payload
from service.store.tokens import hold_quota


class JobsMixin(StoreBase):
    """Submitting, reading and cancelling jobs."""

    @cached_property
    def _version(self) -> Executable:
        """The columns of a :class:`JobVersion`, by job id: one query (the progress from the
        job's kind's table, :meth:`~service.store.kinds.KindTable.done`)."""
        tables = self.kinds.tables()
        done = case(*((JobRow.kind.in_(names), t.done()) for t, names in tables.items()), else_=0)
        return select(
            JobRow.updated_at,
            JobRow.status,
            JobRow.attempts,
            done,
            JobRow.cancel_requested,
            JobRow.kind,
        ).where(JobRow.id == bindparam("job_id"))

    def create_job(
        self,
        payload: Payload,
        *,
        priority: int = 0,
        name: str | None = None,
        idempotency_key: str | None = None,
        fingerprint: str = "",
        submitted_by: str | None = None,
        quota: int | None = None,
    ) -> tuple[Job, bool]:
        """Queue a job of the kind whose handler accepts ``payload`` (an ``EvolutionSettings``:
        an evolution, an ``AnalysisSpec``: an analysis, see :mod:`service.store.kinds`); returns
        the job and whether it is new (False: the job the idempotency key created earlier).
        ``submitted_by``: the token's name it records (None: an open service's); ``quota``: the
        most queued and running jobs of ``submitted_by`` with this one
        (:class:`~service.store.tokens.QuotaExceededError` beyond; None: no quota), counted in
        the transaction that inserts it."""
        kind = self.kinds.of(payload)
        for _ in range(3):
            try:
                with self._writing() as tx:
                    if idempotency_key is not None:
                        earlier = tx.get(IdempotencyKeyRow, idempotency_key)
                        if earlier is not None:
                            if earlier.fingerprint != fingerprint:
                                raise IdempotencyConflictError(idempotency_key)
                            return self._job(tx, earlier.job_id), False
                    hold_quota(tx, submitted_by, quota, 1)
                    row = new_job_row(kind.name, payload, priority, name, self._now(tx))
                    row.submitted_by = submitted_by
                    tx.add(row)
                    tx.flush()
                    kind.table.create(tx, row.id, payload)
                    if idempotency_key is not None:
                        tx.add(
                            IdempotencyKeyRow(
                                key=idempotency_key,
                                fingerprint=fingerprint,
                                job_id=row.id,
                                created_at=row.created_at,
                            )
                        )
                    tx.flush()
                    return self._jobs(tx, [row])[0], True
            except IntegrityError:
                continue  # another request took the key first: read its job
        raise StoreError(f"could not create a job for idempotency key {idempotency_key!r}")

    def get_job(self, job_id: str) -> Job:
        """The job with its attempts, or :class:`JobNotFoundError`."""
        with self._reading() as tx:
            return self._job(tx, job_id)

    def job_version(self, job_id: str) -> JobVersion:
        """The job's version (one small query; :class:`JobNotFoundError` for no such job)."""
        if not is_job_id(job_id):
            raise JobNotFoundError(job_id)
        row = self._peek(self._version, job_id=job_id)
        if row is None:
            raise JobNotFoundError(job_id)
        return JobVersion._make(row)

    def list_jobs(
        self,
        *,
        status: JobStatus | None = None,
        mode: str | None = None,
        kinds: Collection[str] | None = None,
        study_id: str | None = None,
        submitted_by: str | None = None,
        offset: int = 0,
        limit: int = 50,
    ) -> tuple[list[Job], int]:
        """A page of jobs (of ``kinds``, all when None; of the study ``study_id`` when given;
        submitted by the token named ``submitted_by`` when given, exactly), newest first, and
        how many match."""
        where: list[ColumnElement[bool]] = []
        if submitted_by is not None:
            where.append(JobRow.submitted_by == submitted_by)
        if study_id is not None:
            if not is_job_id(study_id):  # names no study (and PostgreSQL refuses a NUL)
                return [], 0
            where.append(JobRow.study_id == study_id)
        if kinds is not None:
            where.append(JobRow.kind.in_(list(kinds)))
        if status is not None:
            where.append(JobRow.status == status)
        if mode is not None:
            tables = self.kinds.tables(kinds)
            where.append(or_(*(table.with_mode(mode) for table in tables)))
        with self._reading() as tx:
            count = tx.scalar(select(func.count()).select_from(JobRow).where(*where)) or 0
            rows = list(
                tx.scalars(
                    select(JobRow)
                    .where(*where)
                    .order_by(JobRow.seq.desc())
                    .offset(offset)
                    .limit(limit)
                )
            )
            return self._jobs(tx, rows), count

    def request_cancel(self, job_id: str, *, by: str | None = None) -> Job:
        """Cancel a queued job now, a running one between two generations; ``by``: only if
        that name submitted it (None: whoever did, an admin's cancel).

        Raises :class:`JobNotFoundError`, :class:`NotYoursError` for someone else's job, or
        :class:`JobFinishedError` for a finished job."""
        if not is_job_id(job_id):
            raise JobNotFoundError(job_id)
        with self._writing() as tx:
            now = self._now(tx)
            row = tx.scalar(select(JobRow).where(JobRow.id == job_id).with_for_update())
            if row is None:
                raise JobNotFoundError(job_id)
            if by is not None and row.submitted_by != by:
                raise NotYoursError(f"job {job_id}")
            if row.status.finished:
                raise JobFinishedError(f"job {job_id} is {row.status}")
            cancel(row, now)
            tx.flush()
            return self._job(tx, job_id)


def cancel(row: JobRow, now: datetime) -> None:
    """Request that the unfinished job ``row`` be cancelled: a queued one is cancelled now, a
    running one by its worker after its current generation."""
    row.cancel_requested, row.updated_at = True, now
    if row.status == JobStatus.QUEUED:
        move(row, JobStatus.CANCELLED)
        row.finished_at = now


def new_job_row(
    kind: str, payload: Payload, priority: int, name: str | None, now: datetime
) -> JobRow:
    return JobRow(
        id=new_job_id(),
        kind=kind,
        payload=payload.to_dict(),
        name=name,
        status=JobStatus.QUEUED,
        priority=priority,
        attempts=0,
        not_before=now,
        cancel_requested=False,
        created_at=now,
        updated_at=now,
    )
