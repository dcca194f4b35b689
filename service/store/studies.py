"""Studies: creating one with all its jobs (in one transaction, with its idempotency key),
reading, listing and cancelling them. What a study shows of its jobs taken together (counts
per state, generations, times: :class:`~service.records.StudyTotals`) is one grouped query,
for one study or a page of them.

A study's jobs are ordinary jobs (``jobs`` rows of their kind, with their kind's row); only
their ``study_id``, ``variant`` and ``variant_index`` say which study made them. The queue
(claiming, leases, retries) never reads those columns.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from functools import cached_property
from typing import Any

from sqlalchemy import ColumnElement, Executable, bindparam, case, func, insert, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from service.models import EvolutionRow, JobRow, StudyRow
from service.records import Job, JobStatus, Study, StudyStatus, StudyTotals, StudyVersion
from service.store.base import (
    IdempotencyConflictError,
    NotYoursError,
    StoreBase,
    StoreError,
    StudyFinishedError,
    StudyNotFoundError,
    is_job_id,
    new_job_id,
)
from service.store.convert import record_of
from service.store.jobs import cancel, new_job_row
from service.store.kinds import Payload
from service.store.tokens import hold_quota


@dataclass(frozen=True)
class StudyJob:
    """One job a new study makes: its payload, priority, name, variant values and index."""

    payload: Payload
    priority: int
    name: str
    variant: dict[str, Any]
    index: int


class StudiesMixin(StoreBase):
    """Creating, reading, listing and cancelling studies."""

    @cached_property
    def _study_version(self) -> Executable:
        """The columns of a :class:`StudyVersion`, by study id: one aggregate query over its
        jobs (the progress from each job's kind's table)."""
        tables = self.kinds.tables()
        done = case(*((JobRow.kind.in_(names), t.done()) for t, names in tables.items()), else_=0)
        states = [func.sum(case((JobRow.status == s, 1), else_=0)) for s in JobStatus]
        return select(
            func.count(),
            func.max(JobRow.updated_at),
            func.sum(JobRow.attempts),
            func.sum(done),
            func.sum(case((JobRow.cancel_requested, 1), else_=0)),
            *states,
        ).where(JobRow.study_id == bindparam("study_id"))

    def create_study(
        self,
        name: str,
        request: dict[str, Any],
        replicate_over: str,
        jobs: Sequence[StudyJob],
        *,
        idempotency_key: str | None = None,
        fingerprint: str = "",
        submitted_by: str | None = None,
        quota: int | None = None,
    ) -> tuple[Study, bool]:
        """Create the study and queue all its ``jobs`` in one transaction (any failure creates
        nothing); returns the study and whether it is new (False: the study the idempotency
        key created earlier, :class:`IdempotencyConflictError` if for another request). A study
        has at least one job (``ValueError`` otherwise). ``submitted_by``: the token's name the
        study and each of its jobs record; ``quota``: the most queued and running jobs of
        ``submitted_by`` with all of the study's (:class:`~service.store.tokens.QuotaExceededError`
        beyond; None: no quota), counted in the transaction that inserts them."""
        if not jobs:
            raise ValueError("a study has at least one job")
        for _ in range(3):
            try:
                with self._writing() as tx:
                    if idempotency_key is not None:
                        earlier = tx.scalar(
                            select(StudyRow).where(StudyRow.idempotency_key == idempotency_key)
                        )
                        if earlier is not None:
                            if earlier.fingerprint != fingerprint:
                                raise IdempotencyConflictError(idempotency_key)
                            return self._study(tx, earlier.id), False
                    hold_quota(tx, submitted_by, quota, len(jobs))
                    now = self._now(tx)
                    budgets = [self.kinds.of(j.payload).budget(j.payload).lane_steps for j in jobs]
                    row = StudyRow(
                        id=new_job_id(),
                        name=name,
                        request=request,
                        replicate_over=replicate_over,
                        variants=len(jobs),
                        lane_steps=sum(budgets),
                        max_job_lane_steps=max(budgets),
                        idempotency_key=idempotency_key,
                        fingerprint=None if idempotency_key is None else fingerprint,
                        created_at=now,
                        submitted_by=submitted_by,
                    )
                    tx.add(row)
                    tx.flush()
                    self._add_jobs(tx, row.id, jobs, now, submitted_by)
                    return self._study(tx, row.id), True
            except IntegrityError:
                if idempotency_key is None:
                    raise
                continue  # another request took the key first: read its study
        raise StoreError(f"could not create a study for idempotency key {idempotency_key!r}")

    def _add_jobs(
        self,
        tx: Session,
        study_id: str,
        jobs: Sequence[StudyJob],
        now: datetime,
        submitted_by: str | None,
    ) -> None:
        """Insert the study's jobs (one statement for their ``jobs`` rows), then each one's row
        of its kind's table (its handler's :meth:`~service.store.kinds.KindTable.create`)."""
        kinds = [self.kinds.of(job.payload) for job in jobs]
        columns = [c.key for c in JobRow.__table__.columns if c.key != "seq"]
        values: list[dict[str, Any]] = []
        for job, kind in zip(jobs, kinds, strict=True):
            row = new_job_row(kind.name, job.payload, job.priority, job.name, now)
            row.study_id, row.variant, row.variant_index = study_id, job.variant, job.index
            row.submitted_by = submitted_by
            values.append({key: getattr(row, key) for key in columns})
        tx.execute(insert(JobRow), values)
        for job, kind, value in zip(jobs, kinds, values, strict=True):
            kind.table.create(tx, value["id"], job.payload)
        tx.flush()

    def get_study(self, study_id: str) -> Study:
        """The study with its jobs, or :class:`StudyNotFoundError`."""
        with self._reading() as tx:
            return self._study(tx, study_id)

    def study_version(self, study_id: str) -> StudyVersion:
        """The study's version (one aggregate query; :class:`StudyNotFoundError` for none)."""
        if not is_job_id(study_id):
            raise StudyNotFoundError(study_id)
        row = self._peek(self._study_version, study_id=study_id)
        if row is None or not row[0]:  # a study has at least one job
            raise StudyNotFoundError(study_id)
        jobs, updated_at, attempts, done, cancels, *states = tuple(row)
        return StudyVersion(
            int(jobs),
            updated_at,
            int(attempts or 0),
            int(done or 0),
            int(cancels or 0),
            tuple(int(n or 0) for n in states),
        )

    def list_studies(
        self,
        *,
        status: StudyStatus | None = None,
        name: str | None = None,
        submitted_by: str | None = None,
        offset: int = 0,
        limit: int = 20,
    ) -> tuple[list[Study], int]:
        """A page of studies, newest first, and how many match: ``status`` (derived from their
        jobs, :meth:`StudyStatus.of`), ``name``: contained in the study's name, case aside,
        ``submitted_by``: the name of the token that created it, exactly."""
        where: list[ColumnElement[bool]] = []
        if submitted_by is not None:
            where.append(StudyRow.submitted_by == submitted_by)
        if name is not None:
            where.append(func.lower(StudyRow.name).contains(name.lower(), autoescape=True))
        with self._reading() as tx:
            newest = select(StudyRow.id).where(*where).order_by(StudyRow.seq.desc())
            if status is None:
                count = tx.scalar(select(func.count()).select_from(StudyRow).where(*where)) or 0
                ids = list(tx.scalars(newest.offset(offset).limit(limit)))
                totals = self._totals(tx, StudyRow.id.in_(ids))
            else:  # the state is derived: from the jobs of every candidate
                totals = self._totals(tx, *where)
                matching = [i for i in tx.scalars(newest) if totals[i].status == status]
                count, ids = len(matching), matching[offset : offset + limit]
            rows = {r.id: r for r in tx.scalars(select(StudyRow).where(StudyRow.id.in_(ids)))}
            return [_study_of(rows[i], totals[i]) for i in ids], count

    def _totals(self, tx: Session, *where: ColumnElement[bool]) -> dict[str, StudyTotals]:
        """The totals of every study that matches ``where`` (one grouped query over their jobs
        and their evolutions' generations: a study's jobs are evolutions)."""
        unfinished = JobRow.status.in_([s for s in JobStatus if not s.finished])
        left = EvolutionRow.generations_total - EvolutionRow.generations_done
        query = (
            select(
                JobRow.study_id,
                *(func.sum(case((JobRow.status == s, 1), else_=0)) for s in JobStatus),
                func.sum(EvolutionRow.generations_done),
                func.sum(EvolutionRow.generations_total),
                func.sum(case((unfinished, left), else_=0)),
                func.min(JobRow.started_at),
                func.max(JobRow.finished_at),
                func.max(JobRow.updated_at),
            )
            .join(StudyRow, StudyRow.id == JobRow.study_id)
            .join(EvolutionRow, EvolutionRow.job_id == JobRow.id)
            .where(*where)
            .group_by(JobRow.study_id)
        )
        found = {}
        states = len(JobStatus)
        for study_id, *figures in tx.execute(query):
            done, total, remaining, started, finished, updated = figures[states:]
            found[str(study_id)] = StudyTotals(
                counts={s: int(n or 0) for s, n in zip(JobStatus, figures[:states], strict=True)},
                generations_done=int(done or 0),
                generations_total=int(total or 0),
                generations_left=int(remaining or 0),
                started_at=started,
                finished_at=finished,
                updated_at=updated,
            )
        return found

    def cancel_study(self, study_id: str, *, by: str | None = None) -> Study:
        """Request that every unfinished job of the study be cancelled (queued ones at once,
        running ones after their current generation), in one transaction; ``by``: only if that
        name submitted the study (None: whoever did, an admin's cancel).

        Raises :class:`StudyNotFoundError`, :class:`NotYoursError` for someone else's study, or
        :class:`StudyFinishedError` when every job of the study is finished."""
        if not is_job_id(study_id):
            raise StudyNotFoundError(study_id)
        with self._writing() as tx:
            now = self._now(tx)
            found = tx.execute(
                select(StudyRow.id, StudyRow.submitted_by)
                .where(StudyRow.id == study_id)
                .with_for_update()
            ).first()
            if found is None:
                raise StudyNotFoundError(study_id)
            if by is not None and found.submitted_by != by:
                raise NotYoursError(f"study {study_id}")
            rows = list(
                tx.scalars(
                    select(JobRow)
                    .where(JobRow.study_id == study_id)
                    .order_by(JobRow.seq)
                    .with_for_update()
                )
            )
            unfinished = [row for row in rows if not row.status.finished]
            if not unfinished:
                raise StudyFinishedError(f"study {study_id}: every job is finished")
            for row in unfinished:
                cancel(row, now)
            tx.flush()
            return self._study(tx, study_id)

    def _study(self, tx: Session, study_id: str) -> Study:
        """The study ``study_id`` with its jobs."""
        if not is_job_id(study_id):
            raise StudyNotFoundError(study_id)
        query = select(StudyRow).where(StudyRow.id == study_id)
        row = tx.scalar(query.execution_options(populate_existing=True))
        if row is None:
            raise StudyNotFoundError(study_id)
        job_rows = list(
            tx.scalars(
                select(JobRow)
                .where(JobRow.study_id == study_id)
                .order_by(JobRow.variant_index)
                .execution_options(populate_existing=True)
            )
        )
        totals = self._totals(tx, StudyRow.id == study_id)[study_id]
        return _study_of(row, totals, tuple(self._jobs(tx, job_rows)))


def _study_of(row: StudyRow, totals: StudyTotals, jobs: tuple[Job, ...] = ()) -> Study:
    return record_of(Study, row, request=dict(row.request), totals=totals, jobs=jobs)
