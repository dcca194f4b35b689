"""Schemas of the workers resource (``GET /v1/workers``): ``WorkerPublic`` (a job worker
process as the registry knows it, :class:`service.records.WorkerRecord`) and ``WorkersPublic``."""

from __future__ import annotations

from datetime import datetime

from pydantic import Field

from service.choices import Liveness
from service.schemas.common import PublicModel


class WorkerPublic(PublicModel):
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
    jobs: list[str] = Field(description="ids of the jobs it holds now")
    jobs_finished: int = Field(description="jobs it ran to success")
    jobs_failed: int = Field(
        description="its attempts that failed (the run raised an error; the job may be retried)"
    )


class WorkersPublic(PublicModel):
    data: list[WorkerPublic] = Field(
        description="the alive workers (oldest start first), then those gone within the "
        "window (latest gone first)"
    )
