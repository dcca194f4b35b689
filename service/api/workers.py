"""``GET /v1/workers``: the job workers the registry knows (:mod:`service.store.workers`), as of
the database's clock: every alive one, and those gone within ``gone_within`` seconds."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query

from service.api.deps import StoreDep
from service.choices import GONE_WITHIN_SECONDS
from service.schemas.workers import WorkersPublic

router = APIRouter(prefix="/workers", tags=["workers"])
#: The longest window of gone workers a listing asks for: a year, s.
MAX_GONE_WITHIN = 366 * 86400.0


@router.get("", response_model=WorkersPublic)
def list_workers(
    store: StoreDep,
    gone_within: Annotated[
        float,
        Query(
            ge=0,
            le=MAX_GONE_WITHIN,
            description="list the workers gone within this many seconds too (0: only the "
            "alive ones, which are always listed)",
        ),
    ] = GONE_WITHIN_SECONDS,
) -> WorkersPublic:
    """The alive job workers (oldest first), then those gone within ``gone_within`` seconds
    (latest first): host, PID, version, concurrency, the Ray cluster's CPUs, last heartbeat,
    the jobs each holds and what it finished and failed."""
    found = store.list_workers(gone_within)
    return WorkersPublic.model_validate({"data": found})
