"""``GET /metrics``: the service's metrics in Prometheus's text format (:mod:`service.metrics`),
outside ``/v1``. It needs the API token like ``/v1`` unless ``SLIPEVO_METRICS_OPEN`` is set
(for a Prometheus on a private network). A scraper that asks for OpenMetrics (``Accept:
application/openmetrics-text``) gets that format."""

from __future__ import annotations

from fastapi import APIRouter, FastAPI, Request, Response
from prometheus_client.exposition import choose_encoder

from service.api.deps import Requires
from service.choices import Role
from service.metrics import Metrics
from service.schemas.common import responses
from service.settings import ServiceSettings

PATH = "/metrics"
#: The media type of Prometheus's text format, version 0.0.4.
TEXT_FORMAT = "text/plain"

router = APIRouter(tags=["operations"])


@router.get(
    PATH,
    response_class=Response,
    responses={200: {"content": {TEXT_FORMAT: {"schema": {"type": "string"}}},
                     "description": "the metrics, in Prometheus's text format"}},
)  # fmt: skip
def metrics(request: Request) -> Response:
    """Jobs by status and kind, attempts, retries, successes and failures per kind, generation
    times and kernel throughput, workers alive, API request latency (README, Operations)."""
    app_metrics: Metrics = request.app.state.metrics
    encode, media_type = choose_encoder(request.headers.get("accept", ""))
    return Response(encode(app_metrics.registry), media_type=media_type)


def include_metrics(app: FastAPI, settings: ServiceSettings) -> None:
    """Serve ``GET /metrics`` on ``app``: behind the API token unless ``metrics_open``."""
    if settings.metrics_open:
        app.include_router(router)
    else:
        app.include_router(router, dependencies=[Requires(Role.READ)], responses=responses(401))
