"""The service's choices and limits that light processes name — the client and the CLI's
options (``slipevo jobs --status``, ``best --format``, ``plot NAME``, ``watch --poll``, ``study
summary --csv``, ``worker --log-format``) — in a module that imports nothing: no pydantic
model, no store. The schemas and records use them as they are (:mod:`service.records`,
:mod:`service.schemas.jobs`, :mod:`service.schemas.common`).
"""

from __future__ import annotations

from collections.abc import Mapping
from enum import StrEnum

#: The jobs one job worker process runs at once by default, and the most
#: (``SLIPEVO_WORKER_CONCURRENCY``, ``slipevo worker --concurrency``): each job holds a thread, a
#: heartbeat thread and its own evaluator's memory.
WORKER_CONCURRENCY = 1
MAX_WORKER_CONCURRENCY = 64
#: The longest the service holds a read until the resource changes (``?wait=``), seconds.
MAX_WAIT_SECONDS = 60.0
#: The workers registry lists the workers gone within this many seconds by default
#: (``GET /v1/workers?gone_within=``, ``slipevo workers --gone-within``); the alive ones always.
GONE_WITHIN_SECONDS = 3600.0


class JobStatus(StrEnum):
    """A job's place in the queue: ``queued → running → succeeded | failed | cancelled``."""

    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"

    @property
    def finished(self) -> bool:
        """True for the three final states (:data:`FINISHED`)."""
        return self in FINISHED


#: The final states of a job, and of a study (:class:`StudyStatus`, the same words): nothing
#: changes after them. The dashboard has them from ``GET /v1/defaults`` (``statuses``).
FINISHED: tuple[str, ...] = (JobStatus.SUCCEEDED, JobStatus.FAILED, JobStatus.CANCELLED)


class LogFormat(StrEnum):
    """How the API and the job workers log (``SLIPEVO_LOG_FORMAT``, :mod:`service.logs`): one
    line of text per record, or one JSON object per line."""

    PLAIN = "plain"
    JSON = "json"


class BestFormat(StrEnum):
    """How ``GET /jobs/{id}/best`` answers: JSON, or CSV (one row per rule set)."""

    JSON = "json"
    CSV = "csv"


class JobPlot(StrEnum):
    """The figures of a job (``GET /jobs/{id}/plots/{name}``): its fitness over the
    generations, or the stability map of its best rule set."""

    FITNESS = "fitness"
    STABILITY_MAP = "stability_map"


class StudyStatus(StrEnum):
    """A study's state, derived from its jobs' states (:meth:`of`):

    - ``queued``: every job queued;
    - ``running``: any job running, or some finished and some queued;
    - ``succeeded``: every job succeeded;
    - ``failed``: every job finished and any failed;
    - ``cancelled``: every job finished, any cancelled, none failed.
    """

    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"

    @property
    def finished(self) -> bool:
        """True for the three final states (:data:`FINISHED`)."""
        return self in FINISHED

    @classmethod
    def of(cls, counts: Mapping[JobStatus, int]) -> StudyStatus:
        """The state of a study whose jobs are ``counts`` (jobs per state; at least one job)."""
        total = sum(counts.values())
        queued, running = counts.get(JobStatus.QUEUED, 0), counts.get(JobStatus.RUNNING, 0)
        if queued == total:
            return cls.QUEUED
        if running or queued:
            return cls.RUNNING
        if counts.get(JobStatus.SUCCEEDED, 0) == total:
            return cls.SUCCEEDED
        if counts.get(JobStatus.FAILED, 0):
            return cls.FAILED
        return cls.CANCELLED


class SummaryFormat(StrEnum):
    """How ``GET /studies/{id}/summary`` answers: JSON, or CSV (one row per group)."""

    JSON = "json"
    CSV = "csv"


class StudyPlot(StrEnum):
    """The figures of a study (``GET /studies/{id}/plots/{name}``): every run's best so far
    against generation, or one box per group of its runs' final figures."""

    CURVES = "curves"
    BOXES = "boxes"


class Liveness(StrEnum):
    """A job worker's state in the registry: ``alive`` (not stopped, and heard from within
    its lease) or ``gone`` (it stopped cleanly, or was not heard from for a lease)."""

    ALIVE = "alive"
    GONE = "gone"


class Role(StrEnum):
    """What a person's API token may do (``slipevo token create NAME --role ROLE``):

    - ``read``: read every resource, nothing else;
    - ``submit``: also submit jobs, analyses and studies, and cancel its own;
    - ``admin``: everything, cancelling anyone's job included (``SLIPEVO_API_TOKEN`` is one).
    """

    READ = "read"
    SUBMIT = "submit"
    ADMIN = "admin"

    def may(self, needed: Role) -> bool:
        """Whether this role includes ``needed`` (read < submit < admin)."""
        order = (Role.READ, Role.SUBMIT, Role.ADMIN)
        return order.index(self) >= order.index(needed)


#: The longest name of a person's token (``tokens.name``, ``jobs.submitted_by``).
MAX_TOKEN_NAME = 100
#: A token's name: letters, digits and ``. _ @ -``, starting with a letter or a digit (1 to
#: :data:`MAX_TOKEN_NAME` characters; ``api-token`` is ``SLIPEVO_API_TOKEN``'s).
TOKEN_NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._@-]*$"
