"""What the store returns: status enums and frozen records (no ORM object leaves the store).

A record the API serves as it is stored (:class:`Attempt`, :class:`BestSoFar`,
:class:`WorkerRecord`) is a :class:`Record`, a frozen pydantic model whose fields carry the
descriptions the OpenAPI document shows; its response model in :mod:`service.schemas` is a
subclass that adds nothing (a component of the document's own name) and reads the record by
its attributes. The other records are frozen dataclasses the routers derive their answers from.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from enum import StrEnum
from typing import Any, NamedTuple

from pydantic import BaseModel, ConfigDict, Field

from service.choices import JobStatus as JobStatus  # declared there for light processes
from service.choices import Liveness as Liveness
from service.choices import Role
from service.choices import StudyStatus as StudyStatus
from worker.analyses import AnalysisKind
from worker.results import GenerationStats, TerrainFigures

#: The kind of an evolution job (SPEC §5). Every job kind is registered in
#: :data:`service.store.KINDS` (see :mod:`service.store.kinds`).
EVOLUTION = "evolution"
#: The kinds of the analysis jobs: those of :class:`worker.analyses.AnalysisKind`.
ANALYSIS_KINDS: tuple[str, ...] = tuple(kind.value for kind in AnalysisKind)


def is_analysis(kind: str) -> bool:
    """Whether jobs of ``kind`` are analyses."""
    return kind in ANALYSIS_KINDS


class AttemptOutcome(StrEnum):
    """How one attempt (one claim of a job by a worker) ended."""

    RUNNING = "running"  # not ended yet
    SUCCEEDED = "succeeded"
    FAILED = "failed"  # the run raised an error
    LEASE_EXPIRED = "lease_expired"  # the worker stopped heart-beating
    RELEASED = "released"  # the worker shut down and gave the job back (not a failure)
    CANCELLED = "cancelled"


#: Outcomes that count against a job's ``max_attempts`` (a lost lease does not: the worker died,
#: not the job; see :mod:`service.queue`).
FAILURES = (AttemptOutcome.FAILED,)


class Record(BaseModel):
    """A stored record the API serves as it is: frozen; read by attributes (its response model
    validates the record itself); its validator built when first used."""

    model_config = ConfigDict(frozen=True, from_attributes=True, defer_build=True)


class Attempt(Record):
    """One claim of a job by a worker."""

    number: int
    worker_id: str
    outcome: AttemptOutcome
    started_at: datetime
    ended_at: datetime | None
    start_generation: int
    end_generation: int | None
    error: str | None


class BestSoFar(Record):
    """The best genome evaluated so far and its figures."""

    genome: list[float]
    success_rate: float
    mean_recovery: float
    generation: int


@dataclass(frozen=True)
class Detail:
    """What a job's kind keeps in its own table, in the terms every kind shares.

    mode: the model's mode. criterion: an evolution's (None for an analysis). generations_total
    and generations_done: an evolution's generations (an analysis is one step: 1, and 1 done
    once it succeeded). best: an evolution's best rule set so far. result: what the finished
    job computed (an analysis's result; for an evolution, the stability map of its best rule
    set), None until it succeeded.
    """

    mode: str
    criterion: str | None
    generations_total: int
    generations_done: int
    best: BestSoFar | None = None
    result: dict[str, Any] | None = None


@dataclass(frozen=True)
class Job:
    """A job as stored: the queue's fields (its ``jobs`` row and attempts) and what its kind's
    own table says (:class:`Detail`).

    kind: a name of :data:`service.store.KINDS`. settings: the job's payload,
    ``EvolutionSettings.to_dict()`` for an evolution, ``AnalysisSpec.to_dict()`` for an analysis.
    study_id, variant, variant_index: the study the job belongs to, its variant's values (path →
    value, every path the study varies) and 0-based index; None for a job outside a study.
    submitted_by: the name of the token that submitted it (a study's jobs: the study's); None
    for a job from before tokens (revision 0006) or submitted to an open service.
    """

    id: str
    kind: str
    name: str | None
    status: JobStatus
    priority: int
    settings: dict[str, Any]
    cancel_requested: bool
    error: str | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    updated_at: datetime
    attempts: tuple[Attempt, ...]
    detail: Detail
    study_id: str | None = None
    variant: dict[str, Any] | None = None
    variant_index: int | None = None
    submitted_by: str | None = None

    @property
    def mode(self) -> str:
        return self.detail.mode

    @property
    def criterion(self) -> str | None:
        return self.detail.criterion

    @property
    def generations_total(self) -> int:
        return self.detail.generations_total

    @property
    def generations_done(self) -> int:
        return self.detail.generations_done

    @property
    def best(self) -> BestSoFar | None:
        return self.detail.best

    @property
    def result(self) -> dict[str, Any] | None:
        return self.detail.result


class JobVersion(NamedTuple):
    """What changes whenever a job's public record does: every write of the store changes its
    status, its attempt count, its progress (``generations_done``: an evolution's generations
    done, 1 for an analysis once it has its result) or its cancel request, and ``updated_at``
    (a heartbeat only this). ``kind`` never changes."""

    updated_at: datetime
    status: JobStatus
    attempts: int
    generations_done: int
    cancel_requested: bool
    kind: str


@dataclass(frozen=True)
class StudyTotals:
    """A study's jobs taken together: their number per state (every state present),
    generations done and in all, the generations its unfinished jobs have left, the first
    start, the latest finish and the latest change of any of them."""

    counts: dict[JobStatus, int]
    generations_done: int
    generations_total: int
    generations_left: int
    started_at: datetime | None
    finished_at: datetime | None
    updated_at: datetime

    @property
    def status(self) -> StudyStatus:
        return StudyStatus.of(self.counts)


@dataclass(frozen=True)
class Study:
    """A study as stored: its row, its jobs taken together and (when read alone, not in a
    listing, which leaves them out: ``()``) its jobs, by variant index.

    request: the normalised study request (``StudyCreate``'s stored form); replicate_over: the
    path whose values are replicates; variants: how many jobs it made; lane_steps and
    max_job_lane_steps: its work budget (its jobs' summed, the largest job's); submitted_by: the
    name of the token that created it (None: before tokens, or an open service)."""

    id: str
    name: str
    request: dict[str, Any]
    replicate_over: str
    variants: int
    lane_steps: int
    max_job_lane_steps: int
    created_at: datetime
    totals: StudyTotals
    jobs: tuple[Job, ...] = ()
    submitted_by: str | None = None

    @property
    def status(self) -> StudyStatus:
        return self.totals.status


class StudyVersion(NamedTuple):
    """What changes whenever a study's public record does (its jobs' :class:`JobVersion`
    fields, aggregated): its jobs' latest ``updated_at``, attempts and generations done summed,
    cancel requests and jobs per state (in :class:`JobStatus` order)."""

    jobs: int
    updated_at: datetime
    attempts: int
    generations_done: int
    cancel_requested: int
    states: tuple[int, ...]


@dataclass(frozen=True)
class Claim:
    """A job claimed by a worker: ``attempt`` and ``worker_id`` fence every later write;
    ``claimed_at`` is the database's time of the claim."""

    job: Job
    attempt: int
    worker_id: str
    claimed_at: datetime


class Generation(GenerationStats):
    """One recorded generation of a job: its statistics and best genome
    (:class:`worker.results.GenerationStats`), the attempt that recorded it and when."""

    attempt: int
    created_at: datetime


@dataclass(frozen=True)
class GenomeResult:
    """A rule set evaluated by a job, with its figures: over the job's terrains (their
    aggregate) and per terrain (one entry for a single-terrain job)."""

    job_id: str
    mode: str
    genome: list[float]
    success_rate: float
    mean_recovery: float
    generation: int
    terrains: tuple[TerrainFigures, ...] = ()


class WorkerRecord(Record):
    """A job worker process as the registry knows it (:mod:`service.store.workers`). Every
    time is the database's; state and gone_at are as of the database's time of the read."""

    id: str = Field(description="the worker's id (the claims of the jobs it runs name it)")
    state: Liveness = Field(
        description="alive: not stopped and heard from within its lease; gone: it stopped "
        "cleanly, or was not heard from for its lease (killed, its host or database away)"
    )
    gone_at: datetime | None = Field(
        description="when it stopped, or heartbeat_at + lease_seconds (null while alive)"
    )
    host: str
    pid: int
    version: str = Field(description="its slipevo's version")
    concurrency: int = Field(description="jobs it runs at once, at most")
    workers: str = Field(description="where it evaluates: local (its own threads) or ray")
    ray_cpus: float | None = Field(
        description="CPUs of the Ray cluster it sees (null: a local worker, or Ray not up yet)"
    )
    lease_seconds: float = Field(description="how long it counts as alive after a heartbeat")
    started_at: datetime
    heartbeat_at: datetime = Field(description="when it was last heard from")
    stopped_at: datetime | None = Field(description="when it stopped cleanly (null: it did not)")
    jobs: tuple[str, ...] = Field(description="ids of the jobs it holds now")
    jobs_finished: int = Field(description="jobs it ran to success")
    jobs_failed: int = Field(
        description="its attempts that failed (the run raised an error; the job may be retried)"
    )


@dataclass(frozen=True)
class TokenRecord:
    """A person's API token as listed (:mod:`service.store.tokens`): never the token, nor its
    hash. ``touch_due``: (lookups only) its ``last_used_at`` is older than
    :data:`~service.store.tokens.TOUCH_SECONDS` by the database's clock, or unset."""

    seq: int
    name: str
    role: Role
    created_at: datetime
    last_used_at: datetime | None
    revoked_at: datetime | None
    max_active_jobs: int | None
    max_job_lane_steps: float | None
    touch_due: bool = False

    @property
    def revoked(self) -> bool:
        return self.revoked_at is not None
