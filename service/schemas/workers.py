"""Schemas of the workers resource (``GET /v1/workers``): ``WorkerPublic`` (a job worker
process as the registry knows it: the record :class:`service.records.WorkerRecord` as it is)
and ``WorkersPublic``."""

from __future__ import annotations

from pydantic import Field

from service.records import WorkerRecord
from service.schemas.common import PublicModel


class WorkerPublic(WorkerRecord):
    # The record as it is: its fields and their descriptions (and no description of its own).
    pass


class WorkersPublic(PublicModel):
    data: list[WorkerPublic] = Field(
        description="the alive workers (oldest start first), then those gone within the "
        "window (latest gone first)"
    )
