"""The store's foundation: its errors, sessions, the database's clock and the job reader every
part shares."""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import UTC, datetime, timedelta
from typing import Any, ClassVar
from uuid import uuid4

from sqlalchemy import Engine, Executable, Row, select, update
from sqlalchemy.exc import DBAPIError
from sqlalchemy.ext.compiler import compiles
from sqlalchemy.orm import Session, sessionmaker
from sqlalchemy.sql.compiler import SQLCompiler
from sqlalchemy.sql.functions import FunctionElement

from service import db
from service.models import AttemptRow, JobRow, UTCDateTime
from service.queue import RetryStrategy, can_move
from service.records import Claim, Job, JobStatus
from service.store.convert import job_of
from service.store.kinds import Kinds


class StoreError(Exception):
    """Base of the store's errors."""


class JobNotFoundError(StoreError):
    """No job has this id."""


class JobFinishedError(StoreError):
    """The job is already succeeded, failed or cancelled."""


class StudyNotFoundError(StoreError):
    """No study has this id."""


class StudyFinishedError(StoreError):
    """Every job of the study is already succeeded, failed or cancelled."""


class IdempotencyConflictError(StoreError):
    """An idempotency key was used before with a different request."""


class NotYoursError(StoreError):
    """A job or study that someone else submitted: only an admin cancels it."""


class LeaseLostError(StoreError):
    """The claim is no longer the job's current one (its lease expired, or it was cancelled)."""


class IllegalTransitionError(StoreError):
    """A change of a job's status that :data:`service.queue.TRANSITIONS` does not allow."""


def utcnow() -> datetime:
    """This host's clock (UTC): for what the host reports, never for the queue's times."""
    return datetime.now(UTC)


class DatabaseNow(FunctionElement[datetime]):
    """The database's clock, UTC: ``now()`` on PostgreSQL (the transaction's start), on SQLite
    ``'now'`` to the millisecond (the clock of the host that holds the file), written as the
    store writes its datetimes."""

    type = UTCDateTime()
    inherit_cache = True
    name = "database_now"


@compiles(DatabaseNow, "postgresql")
def _postgresql_now(element: DatabaseNow, compiler: SQLCompiler, **kw: Any) -> str:
    return "now()"


@compiles(DatabaseNow, "sqlite")
def _sqlite_now(element: DatabaseNow, compiler: SQLCompiler, **kw: Any) -> str:
    return "strftime('%Y-%m-%d %H:%M:%f000', 'now')"


def move(row: JobRow, target: JobStatus) -> None:
    """Set ``row``'s status to ``target`` if the state machine allows it, else raise
    :class:`IllegalTransitionError` (the row unchanged). Every change of status goes here."""
    if not can_move(row.status, target):
        raise IllegalTransitionError(f"job {row.id}: {row.status} cannot become {target}")
    row.status = target


def moving(source: JobStatus, target: JobStatus) -> Any:
    """The condition of an UPDATE that moves jobs in ``source`` to ``target`` (refused with
    :class:`IllegalTransitionError` before any SQL when the state machine does not allow it)."""
    if not can_move(source, target):
        raise IllegalTransitionError(f"{source} cannot become {target}")
    return JobRow.status == source


def fenced(claim: Claim) -> Any:
    """An UPDATE of the claim's job that matches only while the claim is current."""
    return update(JobRow).where(
        JobRow.id == claim.job.id,
        JobRow.status == JobStatus.RUNNING,
        JobRow.attempts == claim.attempt,
        JobRow.worker_id == claim.worker_id,
    )


def rowcount(result: Any) -> int:
    """The rows an UPDATE matched."""
    return int(result.rowcount)


#: A job's id: 32 lowercase hexadecimal digits (``uuid4().hex``).
_JOB_ID = re.compile(r"[0-9a-f]{32}")


def new_job_id() -> str:
    return uuid4().hex


def is_job_id(text: str) -> bool:
    """Whether ``text`` has the form of a job id (anything else names no job, on any backend:
    PostgreSQL would refuse a NUL in the query, for one)."""
    return _JOB_ID.fullmatch(text) is not None


class StoreBase:
    """Engine, retry strategy, the database's clock and sessions: one transaction per method.

    Every time the store writes or compares (leases, heartbeats, retries, timestamps) is read
    from the database's clock in the transaction that uses it, never from the host's: workers
    on hosts whose clocks differ agree on when a lease runs out. ``shift`` is added to that
    clock (tests move time on with it instead of waiting; it is zero otherwise).
    """

    #: The job kinds the store knows, by name (:data:`service.store.KINDS`).
    kinds: ClassVar[Kinds]

    def __init__(
        self,
        engine: Engine,
        *,
        retry: RetryStrategy | None = None,
        shift: Callable[[], timedelta] | None = None,
    ) -> None:
        self.engine = engine
        self.retry = retry or RetryStrategy()
        self._shift = shift or (lambda: timedelta(0))
        self._read = sessionmaker(engine, expire_on_commit=False)
        self._write = sessionmaker(db.writer(engine), expire_on_commit=False)
        self._peeker = db.peeker(engine)
        #: SQLite: a read is a local file read that no writer blocks (WAL), cheap enough to run
        #: on the API's event loop; PostgreSQL: a network round trip.
        self.reads_are_local = db.is_sqlite(engine)

    def close(self) -> None:
        self.engine.dispose()
        self._peeker.dispose()

    def ping(self) -> None:
        """Raise when the database cannot be reached."""
        with self._reading() as tx:
            tx.execute(select(1))

    def _peek(self, statement: Executable, **params: Any) -> Row[Any] | None:
        """The first row of one read-only statement, run outside any transaction (once more
        when its connection turned out to be dropped, see :func:`service.db.peeker`)."""
        for attempt in (1, 2):
            try:
                with self._peeker.connect() as connection:
                    return connection.execute(statement, params).first()
            except DBAPIError as exc:
                if attempt == 2 or not exc.connection_invalidated:
                    raise
        raise AssertionError("unreachable")

    def _now(self, tx: Session) -> datetime:
        """The database's clock (plus the shift), read in ``tx``."""
        now: datetime | None = tx.scalar(select(DatabaseNow()))
        assert now is not None
        return now + self._shift()

    @contextmanager
    def _reading(self) -> Iterator[Session]:
        with self._read.begin() as tx:
            yield tx

    @contextmanager
    def _writing(self) -> Iterator[Session]:
        with self._write.begin() as tx:
            yield tx

    def _job(self, tx: Session, job_id: str) -> Job:
        if not is_job_id(job_id):
            raise JobNotFoundError(job_id)
        query = select(JobRow).where(JobRow.id == job_id)
        row = tx.scalar(query.execution_options(populate_existing=True))
        if row is None:
            raise JobNotFoundError(job_id)
        return self._jobs(tx, [row])[0]

    def _jobs(self, tx: Session, rows: list[JobRow]) -> list[Job]:
        """The records of the jobs ``rows``: their attempts and their kinds' details (a query
        per table, not per job)."""
        attempts = self._attempts(tx, [row.id for row in rows])
        details = {}
        for table, job_ids in self.kinds.by_table((row.id, row.kind) for row in rows).items():
            details.update(table.details(tx, job_ids))
        return [job_of(row, attempts.get(row.id, []), details[row.id]) for row in rows]

    def _progress(self, tx: Session, row: JobRow) -> int:
        """How far the job got, by its kind (what an attempt starts and ends at)."""
        return self.kinds.named(row.kind).table.progress(tx, row.id)

    def _attempts(self, tx: Session, job_ids: list[str]) -> dict[str, list[AttemptRow]]:
        rows = tx.scalars(
            select(AttemptRow)
            .where(AttemptRow.job_id.in_(job_ids))
            .order_by(AttemptRow.job_id, AttemptRow.number)
        )
        found: dict[str, list[AttemptRow]] = {}
        for row in rows:
            found.setdefault(row.job_id, []).append(row)
        return found
