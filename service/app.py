"""The FastAPI app factory: ``create_app(settings)``; OpenAPI at ``/docs``.

At start-up the store is opened on ``settings.url``, whose schema must be at this code's
revision (``slipevo db upgrade``; :class:`service.db.SchemaVersionError` otherwise).
Errors are answered as the schema documents them (:mod:`service.api.errors`): bad input 422
(never echoed), a body over ``SLIPEVO_MAX_BODY_BYTES`` 413, unknown job 404, finished job 409.
Every answer carries ``X-Request-ID`` (:mod:`service.api.requestid`).
``GET /metrics`` (:mod:`service.api.metrics`) serves the app's own Prometheus registry
(:class:`service.metrics.Metrics`), whose request histogram every request passes through.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import APIRouter, FastAPI

from service.api import (
    analyses,
    defaults,
    errors,
    genomes,
    health,
    jobs,
    me,
    metrics,
    plots,
    studies,
    summaries,
    workers,
)
from service.api.dashboard import include_dashboard
from service.api.deps import Requires
from service.api.health import WorkerProbe
from service.api.polling import Renderings, SharedReads
from service.api.requestid import App, declare
from service.choices import Role
from service.metrics import Metrics, RequestMetrics
from service.queue import RetryStrategy
from service.schemas.common import responses
from service.settings import ServiceSettings
from service.store import Store

API_PREFIX = "/v1"


def create_app(
    settings: ServiceSettings | None = None, *, embedded_worker: WorkerProbe | None = None
) -> FastAPI:
    """The service's app; its store opens when the app starts. ``embedded_worker``: the state
    of the job worker ``slipevo serve`` runs beside it, for ``/healthz`` (None: there is none)."""
    settings = settings or ServiceSettings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        retry = RetryStrategy(
            settings.max_attempts,
            settings.retry_wait_seconds,
            max_worker_deaths=settings.max_worker_deaths,
        )
        app.state.store = Store.open(settings.url, retry=retry)
        try:
            yield
        finally:
            app.state.store.close()

    app = App(
        title="slipevo",
        summary="Evolve adaptation rules for the SLIP hopper (Walker & Hauser 2019)",
        version="1",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.embedded_worker = embedded_worker
    app.state.renderings = Renderings()
    app.state.shared_reads = SharedReads()
    app.state.metrics = Metrics(lambda: app.state.store, settings.metrics_cache_seconds)
    v1 = APIRouter(prefix=API_PREFIX, dependencies=[Requires(Role.READ)], responses=responses(401))
    v1.include_router(jobs.router)
    v1.include_router(plots.router)
    v1.include_router(analyses.router)
    v1.include_router(studies.router)
    v1.include_router(summaries.router)
    v1.include_router(genomes.router)
    v1.include_router(defaults.router)
    v1.include_router(me.router)
    v1.include_router(workers.router)
    app.include_router(v1)
    app.include_router(health.router)
    metrics.include_metrics(app, settings)
    include_dashboard(app)
    errors.install(app, settings.max_body_bytes)
    declare(app)
    app.add_middleware(RequestMetrics, histogram=app.state.metrics.requests)  # outermost
    return app
