"""Jobs: submission (with idempotency keys), reading, listing and cancellation requests."""

from __future__ import annotations

from collections.abc import Collection
from datetime import datetime

from sqlalchemy import ColumnElement, bindparam, func, select
from sqlalchemy.exc import IntegrityError

from service.models import IdempotencyKeyRow, JobRow
from service.records import Job, JobKind, JobStatus, JobVersion
from service.store.base import (
    IdempotencyConflictError,
    JobFinishedError,
    JobNotFoundError,
    StoreBase,
    StoreError,
    is_job_id,
    move,
    new_job_id,
)
from service.store.convert import job_of
from worker.analyses import AnalysisSpec
from worker.settings import EvolutionSettings

#: The columns of a :class:`JobVersion`, by job id.
_VERSION = select(
    JobRow.updated_at,
    JobRow.status,
    JobRow.attempts,
    JobRow.generations_done,
    JobRow.cancel_requested,
    JobRow.kind,
).where(JobRow.id == bindparam("job_id"))


class JobsMixin(StoreBase):
    """Submitting, reading and cancelling jobs."""

    def create_job(
        self,
        settings: EvolutionSettings | AnalysisSpec,
        *,
        priority: int = 0,
        name: str | None = None,
        idempotency_key: str | None = None,
        fingerprint: str = "",
    ) -> tuple[Job, bool]:
        """Queue an evolution (``EvolutionSettings``) or an analysis (``AnalysisSpec``); returns
        the job and whether it is new (False: the job the idempotency key created earlier)."""
        for _ in range(3):
            try:
                with self._writing() as tx:
                    if idempotency_key is not None:
                        earlier = tx.get(IdempotencyKeyRow, idempotency_key)
                        if earlier is not None:
                            if earlier.fingerprint != fingerprint:
                                raise IdempotencyConflictError(idempotency_key)
                            return self._job(tx, earlier.job_id), False
                    row = self._new_job_row(settings, priority, name, self._now(tx))
                    tx.add(row)
                    if idempotency_key is not None:
                        tx.flush()
                        tx.add(
                            IdempotencyKeyRow(
                                key=idempotency_key,
                                fingerprint=fingerprint,
                                job_id=row.id,
                                created_at=row.created_at,
                            )
                        )
                    tx.flush()
                    return job_of(row, []), True
            except IntegrityError:
                continue  # another request took the key first: read its job
        raise StoreError(f"could not create a job for idempotency key {idempotency_key!r}")

    def _new_job_row(
        self,
        settings: EvolutionSettings | AnalysisSpec,
        priority: int,
        name: str | None,
        now: datetime,
    ) -> JobRow:
        if isinstance(settings, AnalysisSpec):  # one step, no generations, no criterion
            kind, criterion, total = JobKind(settings.kind), "", 1
        else:
            kind, criterion = JobKind.EVOLUTION, str(settings.criterion)
            total = settings.generations
        return JobRow(
            id=new_job_id(),
            name=name,
            kind=kind,
            status=JobStatus.QUEUED,
            priority=priority,
            mode=str(settings.mode),
            criterion=criterion,
            settings=settings.to_dict(),
            generations_total=total,
            generations_done=0,
            attempts=0,
            not_before=now,
            cancel_requested=False,
            created_at=now,
            updated_at=now,
        )

    def get_job(self, job_id: str) -> Job:
        """The job with its attempts, or :class:`JobNotFoundError`."""
        with self._reading() as tx:
            return self._job(tx, job_id)

    def job_version(self, job_id: str) -> JobVersion:
        """The job's version (one small query; :class:`JobNotFoundError` for no such job)."""
        if not is_job_id(job_id):
            raise JobNotFoundError(job_id)
        row = self._peek(_VERSION, job_id=job_id)
        if row is None:
            raise JobNotFoundError(job_id)
        return JobVersion._make(row)

    def list_jobs(
        self,
        *,
        status: JobStatus | None = None,
        mode: str | None = None,
        kinds: Collection[JobKind] | None = None,
        offset: int = 0,
        limit: int = 50,
    ) -> tuple[list[Job], int]:
        """A page of jobs (of ``kinds``, all when None), newest first, and how many match."""
        where: list[ColumnElement[bool]] = []
        if kinds is not None:
            where.append(JobRow.kind.in_(list(kinds)))
        if status is not None:
            where.append(JobRow.status == status)
        if mode is not None:
            where.append(JobRow.mode == mode)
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
            attempts = self._attempts(tx, [row.id for row in rows])
            return [job_of(row, attempts.get(row.id, [])) for row in rows], count

    def request_cancel(self, job_id: str) -> Job:
        """Cancel a queued job now, a running one between two generations.

        Raises :class:`JobNotFoundError`, or :class:`JobFinishedError` for a finished job."""
        if not is_job_id(job_id):
            raise JobNotFoundError(job_id)
        with self._writing() as tx:
            now = self._now(tx)
            row = tx.scalar(select(JobRow).where(JobRow.id == job_id).with_for_update())
            if row is None:
                raise JobNotFoundError(job_id)
            if row.status.finished:
                raise JobFinishedError(f"job {job_id} is {row.status}")
            row.cancel_requested, row.updated_at = True, now
            if row.status == JobStatus.QUEUED:
                move(row, JobStatus.CANCELLED)
                row.finished_at = now
            tx.flush()
            return self._job(tx, job_id)
