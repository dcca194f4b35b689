"""``GET /healthz``: the service is up and its database answers (no token needed)."""

from __future__ import annotations

import logging

from fastapi import APIRouter, Response, status
from pydantic import BaseModel

from service.api.deps import StoreDep

router = APIRouter(tags=["health"])
log = logging.getLogger("slipevo.api")


class HealthPublic(BaseModel):
    status: str
    database: str


@router.get("/healthz", response_model=HealthPublic)
def healthz(store: StoreDep, response: Response) -> HealthPublic:
    try:
        store.ping()
    except Exception:
        log.exception("health check: the database does not answer")
        response.status_code = status.HTTP_503_SERVICE_UNAVAILABLE
        return HealthPublic(status="unavailable", database="unreachable")
    return HealthPublic(status="ok", database="ok")
