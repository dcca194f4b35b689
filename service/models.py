"""The tables (SQLAlchemy 2, typed). Only :mod:`service.store` and the migrations use them.

The queue is generic: ``jobs`` knows only what a queue needs, and each job kind keeps its own
data in a table of its own (one row per job, keyed by the job's id), written and read by that
kind's handler in :mod:`service.store.kinds`.

- ``jobs``: one row per submitted job. The queue's fields: ``seq`` (the submission order, the
  tie-break of claiming) and ``id`` (the public id); ``kind`` (the key of the job's handler:
  ``evolution`` or an analysis kind), ``payload`` (what the job runs, as its kind's settings
  dict), ``name``, ``status``, ``priority``; ``attempts`` (claims so far), ``worker_id`` and
  ``lease_expires_at`` (the current claim's owner and the end of its lease), ``not_before``
  (no claim before then: retry waits), ``cancel_requested``, ``error`` (the last failure) and
  the ``created_at``/``started_at``/``finished_at``/``updated_at`` times;
- ``evolutions``: an evolution job's mode and criterion, its generations (total and done), its
  best rule set so far (genome, figures, generation) and ``result``, the stability map of its
  final best rule set;
- ``analyses``: an analysis job's mode and ``result`` (its kind is the job's);
- ``attempts``: every claim of a job by a worker and how it ended (the generations it started
  and ended at: an analysis is one step, 0 to 1);
- ``generations``: one row per evaluated generation of an evolution (statistics and its best
  genome, with its figures per terrain, ``terrains``: NULL in rows from before terrain sets);
- ``checkpoints``: the latest GA state of each evolution (``GAState.to_json``, exact floats);
- ``genomes``: every distinct rule set an evolution evaluated, with its figures (``terrains`` as
  in ``generations``);
- ``idempotency_keys``: ``Idempotency-Key`` header → the job it created;
- ``studies``: one row per study (a named set of evolution jobs made from one request):
  ``seq`` (the creation order) and ``id``, ``name``, ``request`` (the normalised study request),
  ``replicate_over``, ``variants`` (how many jobs it made), its work budget (``lane_steps``,
  its jobs' summed, and ``max_job_lane_steps``, the largest job's), ``created_at``, and its own
  ``idempotency_key`` and ``fingerprint`` (a study's key is not a job's). Its jobs are ordinary
  ``jobs`` rows whose ``study_id`` names it, with the ``variant`` they run (JSON: path → value)
  and its 0-based ``variant_index``; all three are NULL for a job outside a study. Nothing of
  the queue reads them.

- ``workers``: the registry of job worker processes (id, host, PID, version, concurrency,
  workers kind, the Ray cluster's CPUs, lease, start/heartbeat/clean-stop times, the jobs it
  holds, jobs finished and attempts failed); nothing of the queue reads it;
- ``tokens``: a person's API token (name, role, the token's SHA-256, created/last used/revoked
  times, quotas); ``jobs.submitted_by`` and ``studies.submitted_by`` name the token that
  submitted them (NULL: before tokens, or a service without any).

``generations.seconds`` and ``generations.lanes`` are the generation's wall time and the lanes
it evaluated, as the worker measured them (NULL in rows from before revision 0006).

Every table but ``jobs``, ``studies``, ``workers`` and ``tokens`` references ``jobs.id``
(``ON DELETE CASCADE``); ``jobs.study_id`` references ``studies.id``.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    Boolean,
    DateTime,
    Enum,
    Float,
    ForeignKey,
    Index,
    Integer,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
)
from sqlalchemy.engine import Dialect
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

from service.choices import MAX_TOKEN_NAME, Role
from service.records import EVOLUTION, AttemptOutcome, JobStatus


class UTCDateTime(TypeDecorator[datetime]):
    """A timezone-aware UTC datetime on every backend (SQLite stores it naive)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("naive datetimes are not stored")
        value = value.astimezone(UTC)
        return value.replace(tzinfo=None) if dialect.name == "sqlite" else value

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


def _enum(kind: type[Any], name: str) -> Enum:
    """A VARCHAR enum column with a CHECK constraint listing the enum's values."""
    return Enum(
        kind,
        name=name,
        native_enum=False,
        create_constraint=True,
        length=16,
        values_callable=lambda members: [m.value for m in members],
        validate_strings=True,
    )


class Base(DeclarativeBase):
    pass


class JobRow(Base):
    """A job in the queue (see the module)."""

    __tablename__ = "jobs"

    seq: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    id: Mapped[str] = mapped_column(String(32), unique=True)
    kind: Mapped[str] = mapped_column(String(16), default=EVOLUTION, server_default=EVOLUTION)
    payload: Mapped[dict[str, Any]] = mapped_column(JSON)
    name: Mapped[str | None] = mapped_column(String(200))
    status: Mapped[JobStatus] = mapped_column(_enum(JobStatus, "job_status"))
    priority: Mapped[int] = mapped_column(Integer, default=0)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    worker_id: Mapped[str | None] = mapped_column(String(200))
    lease_expires_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    not_before: Mapped[datetime] = mapped_column(UTCDateTime())
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    error: Mapped[str | None] = mapped_column(Text)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime())
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime())
    study_id: Mapped[str | None] = mapped_column(ForeignKey("studies.id"))
    variant: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    variant_index: Mapped[int | None] = mapped_column(Integer)
    submitted_by: Mapped[str | None] = mapped_column(String(MAX_TOKEN_NAME))

    __table_args__ = (
        Index("ix_jobs_queue", "status", "priority", "seq"),
        Index("ix_jobs_kind", "kind", "seq"),
        Index("ix_jobs_study", "study_id", "variant_index"),
        Index("ix_jobs_submitter", "submitted_by", "status"),
    )


class EvolutionRow(Base):
    """An evolution job's own data (see the module)."""

    __tablename__ = "evolutions"

    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), primary_key=True)
    mode: Mapped[str] = mapped_column(String(16))
    criterion: Mapped[str] = mapped_column(String(16))
    generations_total: Mapped[int] = mapped_column(Integer)
    generations_done: Mapped[int] = mapped_column(Integer, default=0)
    best_genome: Mapped[list[float] | None] = mapped_column(JSON)
    best_success_rate: Mapped[float | None] = mapped_column(Float)
    best_mean_recovery: Mapped[float | None] = mapped_column(Float)
    best_generation: Mapped[int | None] = mapped_column(Integer)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON)

    __table_args__ = (Index("ix_evolutions_mode", "mode"),)


class AnalysisRow(Base):
    """An analysis job's own data (see the module)."""

    __tablename__ = "analyses"

    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), primary_key=True)
    mode: Mapped[str] = mapped_column(String(16))
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON)


class AttemptRow(Base):
    __tablename__ = "attempts"

    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), primary_key=True)
    number: Mapped[int] = mapped_column(Integer, primary_key=True)
    worker_id: Mapped[str] = mapped_column(String(200))
    outcome: Mapped[AttemptOutcome] = mapped_column(_enum(AttemptOutcome, "attempt_outcome"))
    started_at: Mapped[datetime] = mapped_column(UTCDateTime())
    ended_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    start_generation: Mapped[int] = mapped_column(Integer)
    end_generation: Mapped[int | None] = mapped_column(Integer)
    error: Mapped[str | None] = mapped_column(Text)


class GenerationRow(Base):
    __tablename__ = "generations"

    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), primary_key=True)
    generation: Mapped[int] = mapped_column(Integer, primary_key=True)
    attempt: Mapped[int] = mapped_column(Integer)
    best_genome: Mapped[list[float]] = mapped_column(JSON)
    best_success_rate: Mapped[float] = mapped_column(Float)
    best_mean_recovery: Mapped[float] = mapped_column(Float)
    mean_success_rate: Mapped[float] = mapped_column(Float)
    median_success_rate: Mapped[float] = mapped_column(Float)
    mean_mean_recovery: Mapped[float] = mapped_column(Float)
    median_mean_recovery: Mapped[float] = mapped_column(Float)
    terrains: Mapped[list[dict[str, float]] | None] = mapped_column(JSON)  # None: before 0003
    created_at: Mapped[datetime] = mapped_column(UTCDateTime())
    seconds: Mapped[float | None] = mapped_column(Float)  # wall time; None: before 0006
    lanes: Mapped[int | None] = mapped_column(BigInteger)  # lanes evaluated; None: before 0006


class CheckpointRow(Base):
    __tablename__ = "checkpoints"

    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), primary_key=True)
    generation: Mapped[int] = mapped_column(Integer)
    state: Mapped[str] = mapped_column(Text)  # GAState.to_json(): floats round-trip exactly
    created_at: Mapped[datetime] = mapped_column(UTCDateTime())


class GenomeRow(Base):
    __tablename__ = "genomes"

    pk: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"))
    key: Mapped[str] = mapped_column(String(160))  # hex of the ten float64s
    genome: Mapped[list[float]] = mapped_column(JSON)
    success_rate: Mapped[float] = mapped_column(Float)
    mean_recovery: Mapped[float] = mapped_column(Float)
    generation: Mapped[int] = mapped_column(Integer)  # the first generation that evaluated it
    terrains: Mapped[list[dict[str, float]] | None] = mapped_column(JSON)  # None: before 0003

    __table_args__ = (
        UniqueConstraint("job_id", "key", name="uq_genomes_job_key"),
        Index("ix_genomes_success", "success_rate", "mean_recovery"),
        Index("ix_genomes_recovery", "mean_recovery", "success_rate"),
    )


class IdempotencyKeyRow(Base):
    __tablename__ = "idempotency_keys"

    key: Mapped[str] = mapped_column(String(200), primary_key=True)
    fingerprint: Mapped[str] = mapped_column(String(64))  # sha256 of the request body
    job_id: Mapped[str] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime())


class StudyRow(Base):
    """A study (see the module)."""

    __tablename__ = "studies"

    seq: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    id: Mapped[str] = mapped_column(String(32), unique=True)
    name: Mapped[str] = mapped_column(String(200))
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    replicate_over: Mapped[str] = mapped_column(String(100))
    variants: Mapped[int] = mapped_column(Integer)
    lane_steps: Mapped[int] = mapped_column(BigInteger)  # its jobs' work budgets summed
    max_job_lane_steps: Mapped[int] = mapped_column(BigInteger)  # the largest of them
    idempotency_key: Mapped[str | None] = mapped_column(String(200), unique=True)
    fingerprint: Mapped[str | None] = mapped_column(String(64))  # sha256 of the request
    created_at: Mapped[datetime] = mapped_column(UTCDateTime())
    submitted_by: Mapped[str | None] = mapped_column(String(MAX_TOKEN_NAME))


class WorkerRow(Base):
    """A job worker process in the registry (see the module)."""

    __tablename__ = "workers"

    id: Mapped[str] = mapped_column(String(200), primary_key=True)
    host: Mapped[str] = mapped_column(String(255))
    pid: Mapped[int] = mapped_column(Integer)
    version: Mapped[str] = mapped_column(String(64))
    concurrency: Mapped[int] = mapped_column(Integer)
    workers: Mapped[str] = mapped_column(String(16))  # local | ray
    ray_cpus: Mapped[float | None] = mapped_column(Float)  # the Ray cluster's; None: local
    lease_seconds: Mapped[float] = mapped_column(Float)
    started_at: Mapped[datetime] = mapped_column(UTCDateTime())
    heartbeat_at: Mapped[datetime] = mapped_column(UTCDateTime())
    stopped_at: Mapped[datetime | None] = mapped_column(UTCDateTime())  # a clean stop
    jobs: Mapped[list[str]] = mapped_column(JSON)  # the ids of the jobs it holds now
    jobs_finished: Mapped[int] = mapped_column(Integer, default=0)
    jobs_failed: Mapped[int] = mapped_column(Integer, default=0)

    __table_args__ = (Index("ix_workers_heartbeat", "heartbeat_at"),)


class TokenRow(Base):
    """A person's API token (see the module): never the token itself, its SHA-256."""

    __tablename__ = "tokens"

    seq: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    name: Mapped[str] = mapped_column(String(MAX_TOKEN_NAME), unique=True)
    role: Mapped[Role] = mapped_column(_enum(Role, "token_role"))
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime())
    last_used_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    revoked_at: Mapped[datetime | None] = mapped_column(UTCDateTime())
    max_active_jobs: Mapped[int | None] = mapped_column(Integer)  # None: no quota
    max_job_lane_steps: Mapped[float | None] = mapped_column(Float)  # None: the service's
