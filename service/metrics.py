"""The Prometheus metrics of ``GET /metrics`` (prometheus-client), one registry per app.

From the database (:meth:`service.store.Store.metrics_snapshot`, read at most every
``SLIPEVO_METRICS_CACHE_SECONDS``; exact, whichever API process answers):

- ``slipevo_jobs{status,kind}`` (gauge): jobs now, every status × registered kind;
- ``slipevo_jobs_started_total{kind}``: attempts (claims of a job by a worker);
  ``slipevo_jobs_retried_total{kind}``: attempts after a job's first;
  ``slipevo_jobs_succeeded_total{kind}``, ``slipevo_jobs_failed_total{kind}``: jobs that ended
  so (counters: they only grow while no job is deleted);
- ``slipevo_generation_seconds`` (histogram): each generation's wall time of evaluation as its
  worker measured it; ``slipevo_generation_lanes_per_second``: its lanes (new genomes ×
  terrains × starts) per second, over the generations that ran lanes — the kernel's throughput;
- ``slipevo_workers_alive`` (gauge): job workers alive in the registry.

In this process: ``slipevo_http_request_duration_seconds{method,route,status}`` (histogram),
every HTTP request's time to its last byte (:class:`RequestMetrics`), ``route`` being the
template of the route that answered (``/v1/jobs/{job_id}``, :class:`RouteTemplates`;
``unmatched`` when none did) and ``method`` one of :data:`METHODS` (``other`` otherwise), so
that no label takes unbounded values; and prometheus-client's process and platform collectors
(``process_*``, ``python_info``).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator

from fastapi.routing import RouteContext, iter_route_contexts
from prometheus_client import (
    CollectorRegistry,
    Histogram,
    PlatformCollector,
    ProcessCollector,
)
from prometheus_client.core import (
    CounterMetricFamily,
    GaugeMetricFamily,
    HistogramMetricFamily,
    Metric,
)
from prometheus_client.registry import Collector
from prometheus_client.utils import floatToGoString
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.choices import JobStatus
from service.store import Store
from service.store.metrics import Histogram as Counts
from service.store.metrics import MetricsSnapshot

#: Upper bounds of the generation-time buckets, seconds.
GENERATION_SECONDS = (0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120, 300, 600,
                      1800, 3600)  # fmt: skip
#: Upper bounds of the kernel-throughput buckets, lanes per second.
LANES_PER_SECOND = (100, 250, 500, 1e3, 2.5e3, 5e3, 1e4, 2.5e4, 5e4, 1e5, 2.5e5, 5e5, 1e6, 2.5e6,
                    5e6, 1e7)  # fmt: skip
#: The ``method`` label's values; any other method is ``other``.
METHODS = frozenset({"GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"})
#: The ``route`` label of a request no route matched.
UNMATCHED = "unmatched"


class DatabaseCollector(Collector):
    """The database's figures (see the module), read through ``store()`` at most every
    ``cache_seconds`` (0: at every collection)."""

    def __init__(self, store: Callable[[], Store], cache_seconds: float) -> None:
        self.store = store
        self.cache_seconds = cache_seconds
        self._lock = threading.Lock()
        self._snapshot: MetricsSnapshot | None = None
        self._read_at = 0.0

    def snapshot(self) -> MetricsSnapshot:
        """The figures, from the cache while it is fresh."""
        with self._lock:
            now = time.monotonic()
            if self._snapshot is None or now - self._read_at >= self.cache_seconds:
                self._snapshot = self.store().metrics_snapshot(GENERATION_SECONDS, LANES_PER_SECOND)
                self._read_at = now
            return self._snapshot

    def describe(self) -> Iterator[Metric]:
        """The families without reading the database (for the registry's name check)."""
        yield from _families(None)

    def collect(self) -> Iterator[Metric]:
        yield from _families(self.snapshot())


def _families(snapshot: MetricsSnapshot | None) -> Iterator[Metric]:
    """The metric families of ``snapshot`` (None: empty, to describe them)."""
    jobs = GaugeMetricFamily("slipevo_jobs", "Jobs now, by status and kind",
                             labels=["status", "kind"])  # fmt: skip
    counters = {
        name: CounterMetricFamily(f"slipevo_jobs_{name}", text, labels=["kind"])
        for name, text in (
            ("started", "Attempts: claims of a job by a worker"),
            ("succeeded", "Jobs that succeeded"),
            ("failed", "Jobs that failed"),
            ("retried", "Attempts after a job's first"),
        )
    }
    alive = GaugeMetricFamily("slipevo_workers_alive", "Job workers alive in the registry")
    seconds_text = "Wall time of a generation's evaluation, as its worker measured it"
    rate_text = "Lanes the kernel ran per second of a generation's evaluation"
    if snapshot is None:
        yield from (jobs, *counters.values(), alive)
        yield HistogramMetricFamily("slipevo_generation_seconds", seconds_text)
        yield HistogramMetricFamily("slipevo_generation_lanes_per_second", rate_text)
        return
    for kind, counts in snapshot.kinds.items():
        for status, number in counts.jobs.items():
            jobs.add_metric([str(status), kind], number)
        counters["started"].add_metric([kind], counts.attempts)
        counters["succeeded"].add_metric([kind], counts.jobs[JobStatus.SUCCEEDED])
        counters["failed"].add_metric([kind], counts.jobs[JobStatus.FAILED])
        counters["retried"].add_metric([kind], counts.retries)
    alive.add_metric([], snapshot.workers_alive)
    yield from (jobs, *counters.values(), alive)
    yield _histogram("slipevo_generation_seconds", seconds_text, snapshot.generation_seconds)
    yield _histogram("slipevo_generation_lanes_per_second", rate_text, snapshot.lanes_per_second)


def _histogram(name: str, documentation: str, counts: Counts) -> HistogramMetricFamily:
    buckets = [(_le(b), n) for b, n in zip(counts.bounds, counts.buckets, strict=True)]
    return HistogramMetricFamily(
        name, documentation, buckets=[*buckets, ("+Inf", counts.count)], sum_value=counts.total
    )


def _le(bound: float) -> str:
    """A bucket's ``le`` as prometheus-client writes its own (``0.25``, ``1.0``, ``2.5e+06``)."""
    written: str = floatToGoString(bound)  # type: ignore[no-untyped-call]
    return written


class Metrics:
    """An app's registry (never prometheus-client's global one: apps side by side in one
    process keep their own), with its request-latency histogram and database collector."""

    def __init__(self, store: Callable[[], Store], cache_seconds: float) -> None:
        self.registry = CollectorRegistry()
        self.requests = Histogram(
            "slipevo_http_request_duration_seconds",
            "Time to answer an HTTP request, by method, route template and status",
            ["method", "route", "status"],
            registry=self.registry,
        )
        self.database = DatabaseCollector(store, cache_seconds)
        self.registry.register(self.database)
        ProcessCollector(registry=self.registry)
        PlatformCollector(registry=self.registry)


class RouteTemplates:
    """The path template of the route that answered a request (``/v1/jobs/{job_id}``,
    ``/static/{path}``), from FastAPI's route contexts of the app (``iter_route_contexts``:
    an included router's route knows only its own path, ``/jobs/{job_id}``; the context has
    the prefixed one), read at the first request, when every route is registered."""

    def __init__(self) -> None:
        self._contexts: list[RouteContext] | None = None
        self._by_route: dict[int, list[RouteContext]] = {}

    def __call__(self, scope: Scope) -> str:
        """The template of ``scope`` after routing; :data:`UNMATCHED` when no route took it."""
        if self._contexts is None:
            self._contexts = list(iter_route_contexts(scope["app"].routes))
            for context in self._contexts:
                self._by_route.setdefault(id(context.original_route), []).append(context)
        route = scope.get("route")
        if route is None and "endpoint" not in scope:
            return UNMATCHED  # (a mount sets the endpoint, not the route)
        candidates = self._contexts if route is None else self._by_route.get(id(route), [])
        if route is not None and len(candidates) == 1:
            return str(candidates[0].path_format)
        for context in candidates:
            if context.path_regex.match(scope["path"]):
                return str(context.path_format)
        return getattr(route, "path_format", None) or UNMATCHED


class RequestMetrics:
    """ASGI middleware: observes every HTTP request's duration (to its last byte, or its
    error) in ``histogram`` by method, route template and status (see the module)."""

    def __init__(self, app: ASGIApp, histogram: Histogram) -> None:
        self.app = app
        self.histogram = histogram
        self.templates = RouteTemplates()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        start = time.perf_counter()
        status = 500  # what the server answers when the app raises before its response

        async def sending(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
            await send(message)

        try:
            await self.app(scope, receive, sending)
        finally:
            method = scope["method"] if scope["method"] in METHODS else "other"
            labels = self.histogram.labels(method, self.templates(scope), str(status))
            labels.observe(time.perf_counter() - start)
