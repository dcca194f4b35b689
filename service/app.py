"""The FastAPI app factory: ``create_app(settings)``; OpenAPI at ``/docs``.

At start-up the store is opened on ``settings.url`` and migrated (``alembic upgrade head``).
Store errors become HTTP errors here: unknown job 404, finished job 409, a reused
idempotency key with a different request 422.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import APIRouter, FastAPI, Request, status
from fastapi.responses import JSONResponse

from service.api import analyses, genomes, health, jobs, plots
from service.api.dashboard import include_dashboard
from service.api.deps import TokenDep
from service.queue import RetryStrategy
from service.settings import ServiceSettings
from service.store import (
    IdempotencyConflictError,
    JobFinishedError,
    JobNotFoundError,
    Store,
    StoreError,
)

API_PREFIX = "/v1"
_STATUS: dict[type[StoreError], int] = {
    JobNotFoundError: status.HTTP_404_NOT_FOUND,
    JobFinishedError: status.HTTP_409_CONFLICT,
    IdempotencyConflictError: status.HTTP_422_UNPROCESSABLE_CONTENT,
}
_DETAIL: dict[type[StoreError], str] = {
    JobNotFoundError: "no job has the id {}",
    JobFinishedError: "{}: only queued or running jobs can be cancelled",
    IdempotencyConflictError: "Idempotency-Key {!r} was used for a different request",
}


def create_app(settings: ServiceSettings | None = None) -> FastAPI:
    """The service's app; its store opens (and migrates) when the app starts."""
    settings = settings or ServiceSettings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        retry = RetryStrategy(settings.max_attempts, settings.retry_wait_seconds)
        app.state.store = Store.open(settings.url, retry=retry)
        try:
            yield
        finally:
            app.state.store.close()

    app = FastAPI(
        title="slipevo",
        summary="Evolve adaptation rules for the SLIP hopper (Walker & Hauser 2019)",
        version="1",
        lifespan=lifespan,
    )
    app.state.settings = settings
    v1 = APIRouter(prefix=API_PREFIX, dependencies=[TokenDep])
    v1.include_router(jobs.router)
    v1.include_router(plots.router)
    v1.include_router(analyses.router)
    v1.include_router(genomes.router)
    app.include_router(v1)
    app.include_router(health.router)
    include_dashboard(app)
    app.add_exception_handler(StoreError, _store_error)
    return app


async def _store_error(request: Request, exc: Exception) -> JSONResponse:
    for kind, code in _STATUS.items():
        if isinstance(exc, kind):
            detail = _DETAIL[kind].format(exc.args[0] if exc.args else exc)
            return JSONResponse({"detail": detail}, status_code=code)
    return JSONResponse({"detail": "internal store error"}, status_code=500)
