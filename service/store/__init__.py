"""The store: every query of the service (the only package that knows SQL).

The queue is generic: :mod:`~service.store.jobs` (submit, read, list, cancel) and
:mod:`~service.store.leases` (claim, heartbeat, end an attempt, requeue expired leases) know
only the ``jobs`` table and reach a job kind's own table through its handler. The job kinds
(:mod:`~service.store.kinds`) are declared by :mod:`~service.store.evolutions` (also: record a
generation) and :mod:`~service.store.analyses` and registered here, in :data:`KINDS`.
:mod:`~service.store.results` reads what evolutions recorded (checkpoints, generations,
genomes); :mod:`~service.store.studies` creates studies with their jobs and reads them (the
queue knows nothing of studies); :mod:`~service.store.tokens` keeps people's API tokens and
holds submissions to their quotas; :mod:`~service.store.workers` is the workers registry (nor
does the queue read it); :mod:`~service.store.metrics` counts what ``GET /metrics`` shows. All
on :mod:`~service.store.base` (errors, sessions) and
:mod:`~service.store.convert` (rows → records).

Every method is one transaction. Writes on SQLite begin with ``BEGIN IMMEDIATE`` (see
:mod:`service.db`), so concurrent writers queue on the busy timeout instead of failing.

Claiming is atomic on both backends: the candidate is selected ``FOR UPDATE SKIP LOCKED`` on
PostgreSQL (SQLite has no row locks and serialises writers), then taken by a conditional
``UPDATE … WHERE id = ? AND status = 'queued'`` whose row count must be 1. A claim is fenced:
every later write of the worker (heartbeat, generation, finish) matches the job's current
attempt number and worker id, and fails with :class:`LeaseLostError` when the job was given to
another worker in the meantime. Every change of a job's status goes through the state machine
(:data:`service.queue.TRANSITIONS`); anything else raises :class:`IllegalTransitionError`.

Every time is the database's clock, read in the transaction that uses it (``now()``; SQLite:
``'now'``), never a worker's: see :class:`~service.store.base.StoreBase`.
"""

from __future__ import annotations

from service import db
from service.queue import RetryStrategy
from service.records import TokenRecord
from service.store import analyses, evolutions
from service.store.base import (
    IdempotencyConflictError,
    IllegalTransitionError,
    JobFinishedError,
    JobNotFoundError,
    LeaseLostError,
    NotYoursError,
    StoreError,
    StudyFinishedError,
    StudyNotFoundError,
    is_job_id,
    utcnow,
)
from service.store.evolutions import EvolutionsMixin
from service.store.jobs import JobsMixin
from service.store.kinds import Kinds
from service.store.leases import LeasesMixin
from service.store.metrics import MetricsMixin
from service.store.results import ResultsMixin
from service.store.studies import StudiesMixin, StudyJob
from service.store.tokens import (
    KEEP,
    QuotaExceededError,
    TokenExistsError,
    TokenNotFoundError,
    TokensMixin,
)
from service.store.workers import WorkersMixin

__all__ = [
    "KEEP",
    "KINDS",
    "IdempotencyConflictError",
    "IllegalTransitionError",
    "JobFinishedError",
    "JobNotFoundError",
    "LeaseLostError",
    "NotYoursError",
    "QuotaExceededError",
    "Store",
    "StoreError",
    "StudyFinishedError",
    "StudyJob",
    "StudyNotFoundError",
    "TokenExistsError",
    "TokenNotFoundError",
    "TokenRecord",
    "is_job_id",
    "utcnow",
]

#: Every job kind, by name: the one place a kind is registered (see :mod:`.kinds`).
KINDS = Kinds(evolutions.KIND, *analyses.KINDS)


class Store(
    JobsMixin,
    LeasesMixin,
    EvolutionsMixin,
    ResultsMixin,
    StudiesMixin,
    TokensMixin,
    MetricsMixin,  # (reads the registry: before WorkersMixin, its base)
    WorkersMixin,
):
    """Jobs, their attempts, generations, checkpoints and genomes, studies (sets of jobs),
    people's API tokens and the workers registry, in one database."""

    kinds = KINDS

    @classmethod
    def open(cls, url: str, *, retry: RetryStrategy | None = None) -> Store:
        """A store on ``url``; :class:`service.db.SchemaVersionError` unless its schema is at
        this code's revision (``slipevo db upgrade`` upgrades it: opening never does)."""
        engine = db.make_engine(url)
        try:
            db.check_schema(engine)
        except BaseException:
            engine.dispose()
            raise
        return cls(engine, retry=retry)
