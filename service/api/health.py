"""``GET /healthz``: the service is up, its database answers and, under ``slipevo serve`` with
an embedded job worker, that worker is running (no token needed).

Answers 200 ``{"status": "ok", "database": "ok", "worker": ...}``; 503 with ``status``
``unavailable`` when the database does not answer or the embedded worker is down (it died and
is being restarted), ``reason`` saying which — so a container orchestrator sees it. ``worker``
is ``running``, ``down`` or ``none`` (no embedded worker: ``serve --no-worker``, or an app
without one, whose workers run elsewhere; that is healthy).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from typing import Annotated

from fastapi import APIRouter, Depends, Request, Response, status
from pydantic import BaseModel

from service.api.deps import StoreDep

router = APIRouter(tags=["health"])
log = logging.getLogger("slipevo.api")


class WorkerState(StrEnum):
    """The state of the embedded job worker of ``slipevo serve``."""

    RUNNING = "running"
    DOWN = "down"  # it died; a new one is being started
    NONE = "none"  # no embedded worker (the jobs run on workers elsewhere)


@dataclass(frozen=True)
class WorkerReport:
    """What the embedded worker's supervisor reports: its state and, when down, why."""

    state: WorkerState
    reason: str | None = None


#: The app's view of its embedded worker (``create_app(embedded_worker=...)``).
WorkerProbe = Callable[[], WorkerReport]
NO_WORKER = WorkerReport(WorkerState.NONE)


class HealthPublic(BaseModel):
    status: str
    database: str
    worker: WorkerState
    reason: str | None = None


def _worker(request: Request) -> WorkerReport:
    probe: WorkerProbe | None = request.app.state.embedded_worker
    return NO_WORKER if probe is None else probe()


@router.get(
    "/healthz",
    response_model=HealthPublic,
    response_model_exclude_none=True,
    responses={503: {"model": HealthPublic, "description": "database or embedded worker down"}},
)
def healthz(
    store: StoreDep, response: Response, worker: Annotated[WorkerReport, Depends(_worker)]
) -> HealthPublic:
    try:
        store.ping()
    except Exception:
        log.exception("health check: the database does not answer")
        response.status_code = status.HTTP_503_SERVICE_UNAVAILABLE
        return HealthPublic(
            status="unavailable",
            database="unreachable",
            worker=worker.state,
            reason="the database does not answer",
        )
    if worker.state == WorkerState.DOWN:
        response.status_code = status.HTTP_503_SERVICE_UNAVAILABLE
        return HealthPublic(
            status="unavailable", database="ok", worker=worker.state, reason=worker.reason
        )
    return HealthPublic(status="ok", database="ok", worker=worker.state)
