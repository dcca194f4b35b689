"""The service's choices and limits that light processes name — the client and the CLI's
options (``slipevo jobs --status``, ``best --format``, ``plot NAME``, ``watch --poll``) — in a
module that imports nothing: no pydantic model, no store. The schemas and records use them as
they are (:mod:`service.records`, :mod:`service.schemas.jobs`, :mod:`service.schemas.common`).
"""

from __future__ import annotations

from enum import StrEnum

#: The longest the service holds a read until the resource changes (``?wait=``), seconds.
MAX_WAIT_SECONDS = 60.0


class JobStatus(StrEnum):
    """A job's place in the queue: ``queued → running → succeeded | failed | cancelled``."""

    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"

    @property
    def finished(self) -> bool:
        """True for the three final states."""
        return self in (JobStatus.SUCCEEDED, JobStatus.FAILED, JobStatus.CANCELLED)


class BestFormat(StrEnum):
    """How ``GET /jobs/{id}/best`` answers: JSON, or CSV (one row per rule set)."""

    JSON = "json"
    CSV = "csv"


class JobPlot(StrEnum):
    """The figures of a job (``GET /jobs/{id}/plots/{name}``): its fitness over the
    generations, or the stability map of its best rule set."""

    FITNESS = "fitness"
    STABILITY_MAP = "stability_map"
