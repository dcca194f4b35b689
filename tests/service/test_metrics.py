"""``GET /metrics`` against the database: after a known sequence of jobs (two evolutions
succeed, one succeeds on its second attempt, one fails both, one is cancelled, an analysis
waits) every job, attempt and generation figure the endpoint shows is the one plain SQL counts;
the generations record their wall time and the lanes the kernel ran (the first generation:
population × starts, a later one only its new genomes'); the request histogram is labelled by
route template; the workers alive are the registry's; the token guards it unless
SLIPEVO_METRICS_OPEN; the figures are cached for SLIPEVO_METRICS_CACHE_SECONDS (SQLite and
PostgreSQL)."""

from __future__ import annotations

import copy
import math
import time
from collections import Counter
from collections.abc import Iterator
from contextlib import AbstractContextManager
from typing import Any

import pytest
from fastapi.testclient import TestClient
from prometheus_client.parser import text_string_to_metric_families
from small import small_settings
from sqlalchemy import create_engine, text
from subprocesses import upgraded

from service.app import create_app
from service.jobworker import JobWorker
from service.metrics import GENERATION_SECONDS, LANES_PER_SECOND, UNMATCHED
from service.queue import RetryStrategy
from service.settings import ServiceSettings
from service.store import Store
from worker.evaluators import Evaluator
from worker.run import Workers, evaluator_for
from worker.runners import Check
from worker.settings import EvolutionSettings

TOKEN = "m3trics"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
STARTS = 4 * 4  # the grid's starts; one terrain
POPULATION = 6
JOB: dict[str, Any] = {
    "mode": "online",
    "criterion": "success_rate",
    "generations": 2,
    "population": POPULATION,
    "seed": 11,
    "grid": {
        "angles": {"min": 60, "max": 80, "count": 4},
        "stiffness": {"min": 10_000, "max": 40_000, "count": 4},
    },
    "scenario": {"t_max": 5},
}
MAP = {"kind": "stability_map", "genome": [0, 1, 0, 0.93, 0.4, 0, 1, 1, 0.04, 0.72],
       "mode": "online", "grid": JOB["grid"], "scenario": {"t_max": 5}}  # fmt: skip
#: The seeds of the evolution that fails its first attempt and of the one that fails every one.
FLAKY, DOOMED = 13, 14

Samples = dict[tuple[str, frozenset[tuple[str, str]]], float]

#: The independent counts, in plain SQL.
JOBS = "SELECT kind, status, count(*) FROM jobs GROUP BY kind, status"
ATTEMPTS = "SELECT j.kind, count(*) FROM attempts a JOIN jobs j ON j.id = a.job_id GROUP BY j.kind"
RETRIES = (
    "SELECT j.kind, count(*) FROM attempts a JOIN jobs j ON j.id = a.job_id"
    " WHERE a.number > 1 GROUP BY j.kind"
)
#: Each generation's time and lanes, with the genomes it was the first of its job to evaluate.
GENERATIONS = (
    "SELECT g.job_id, g.generation, g.seconds, g.lanes, (SELECT count(*) FROM genomes n"
    " WHERE n.job_id = g.job_id AND n.generation = g.generation) FROM generations g"
)


def job(seed: int) -> dict[str, Any]:
    body = copy.deepcopy(JOB)
    body["seed"] = seed
    return body


def settings_for(database_url: str, **extra: Any) -> ServiceSettings:
    values: dict[str, Any] = {
        "database_url": upgraded(database_url),
        "api_token": TOKEN,
        "metrics_cache_seconds": 0,
        "max_attempts": 2,
        "poll_seconds": 0.01,
        "workers": "local",
        **extra,
    }
    return ServiceSettings(**values)


def scrape(client: TestClient) -> Samples:
    """Every sample of ``/metrics``, by name and labels."""
    response = client.get("/metrics", headers=AUTH)
    assert response.status_code == 200, response.text
    assert response.headers["content-type"].startswith("text/plain; version=0.0.4")
    return {
        (sample.name, frozenset(sample.labels.items())): sample.value
        for family in text_string_to_metric_families(response.text)
        for sample in family.samples
    }


def value(samples: Samples, name: str, **labels: str) -> float:
    return samples[(name, frozenset(labels.items()))]


class Breaking:
    """The real evaluators (:func:`worker.run.evaluator_for`), but the evolution of seed FLAKY
    raises in its first attempt and that of seed DOOMED in every one."""

    def __init__(self) -> None:
        self.raised: Counter[int] = Counter()

    def __call__(
        self, settings: EvolutionSettings, workers: Workers, check: Check
    ) -> AbstractContextManager[Evaluator]:
        if settings.seed == DOOMED or (settings.seed == FLAKY and not self.raised[FLAKY]):
            self.raised[settings.seed] += 1
            raise RuntimeError(f"seed {settings.seed}: the evaluator broke")
        return evaluator_for(settings, workers, check=check)


@pytest.fixture
def client(database_url: str) -> Iterator[TestClient]:
    with TestClient(create_app(settings_for(database_url))) as test_client:
        yield test_client


def post(client: TestClient, path: str, body: dict[str, Any]) -> str:
    response = client.post(path, json=body, headers=AUTH)
    assert response.status_code == 201, response.text
    job_id: str = response.json()["id"]
    return job_id


def run_sequence(client: TestClient, database_url: str) -> dict[str, str]:
    """The known sequence (see the module), the jobs run by a worker with a store of its own;
    the job ids by role."""
    seeds = {"ok": 11, "also_ok": 12, "flaky": FLAKY, "doomed": DOOMED, "cancelled": 15}
    ids = {name: post(client, "/v1/jobs", job(seed)) for name, seed in seeds.items()}
    assert client.post(f"/v1/jobs/{ids['cancelled']}/cancel", headers=AUTH).status_code == 200
    settings = settings_for(database_url)
    store = Store.open(settings.url, retry=RetryStrategy(settings.max_attempts, 0.0))
    try:
        worker = JobWorker(store, settings, workers="local", evaluators=Breaking())
        worker.run(until_idle=True)
    finally:
        store.close()
    ids["waiting"] = post(client, "/v1/analyses", MAP)
    return ids


def rows(database_url: str, query: str) -> list[Any]:
    engine = create_engine(database_url)
    try:
        with engine.connect() as connection:
            return list(connection.execute(text(query)))
    finally:
        engine.dispose()


def test_the_figures_are_the_databases(client: TestClient, database_url: str) -> None:
    run_sequence(client, database_url)
    samples = scrape(client)
    kinds = {kind for (name, labels), _ in samples.items() if name == "slipevo_jobs"
             for key, kind in labels if key == "kind"}  # fmt: skip
    assert {"evolution", "stability_map"} <= kinds
    counted = {(k, s): n for k, s, n in rows(database_url, JOBS)}
    for kind in kinds:
        for status in ("queued", "running", "succeeded", "failed", "cancelled"):
            shown = value(samples, "slipevo_jobs", status=status, kind=kind)
            assert shown == counted.get((kind, status), 0), (kind, status)
    assert counted == {("evolution", "succeeded"): 3, ("evolution", "failed"): 1,
                       ("evolution", "cancelled"): 1, ("stability_map", "queued"): 1}  # fmt: skip

    attempts = dict(rows(database_url, ATTEMPTS))
    retried = dict(rows(database_url, RETRIES))
    assert attempts == {"evolution": 6} and retried == {"evolution": 2}  # 1+1+2+2; two retries
    for kind in kinds:
        labels = {"kind": kind}
        assert value(samples, "slipevo_jobs_started_total", **labels) == attempts.get(kind, 0)
        assert value(samples, "slipevo_jobs_retried_total", **labels) == retried.get(kind, 0)
        for status in ("succeeded", "failed"):
            shown = value(samples, f"slipevo_jobs_{status}_total", **labels)
            assert shown == counted.get((kind, status), 0), (kind, status)


def test_the_generation_histograms_are_the_databases(client: TestClient, database_url: str) -> None:
    run_sequence(client, database_url)
    samples = scrape(client)
    timings = rows(database_url, "SELECT seconds, lanes FROM generations")
    assert len(timings) == 6  # three evolutions succeeded, two generations each
    seconds = [s for s, _ in timings]
    rates = [lanes / s for s, lanes in timings if lanes > 0 and s > 0]
    for name, observed, bounds in (
        ("slipevo_generation_seconds", seconds, GENERATION_SECONDS),
        ("slipevo_generation_lanes_per_second", rates, LANES_PER_SECOND),
    ):
        assert value(samples, f"{name}_count") == len(observed)
        assert value(samples, f"{name}_sum") == pytest.approx(sum(observed), rel=1e-9)
        for bound in bounds:
            le = next(le for (n, labels), _ in samples.items() if n == f"{name}_bucket"
                      for key, le in labels if key == "le" and float(le) == bound)  # fmt: skip
            below = sum(1 for o in observed if o <= bound)
            assert value(samples, f"{name}_bucket", le=le) == below, (name, bound)
        assert value(samples, f"{name}_bucket", le="+Inf") == len(observed)


def test_each_generation_records_its_time_and_the_lanes_the_kernel_ran(
    client: TestClient, database_url: str
) -> None:
    """Lanes: the first generation's whole population × starts; a later one only its genomes
    no earlier generation of the job evaluated (the ``genomes`` table: each distinct one with
    the first generation that evaluated it), its elites and duplicates coming from the cache."""
    ids = run_sequence(client, database_url)
    done = [ids["ok"], ids["also_ok"], ids["flaky"]]
    recorded = rows(database_url, GENERATIONS)
    assert sorted((job_id, generation) for job_id, generation, *_ in recorded) == sorted(
        (job_id, generation) for job_id in done for generation in (0, 1)
    )
    for _, generation, seconds, lanes, new in recorded:
        assert 0 < seconds < 60 and math.isfinite(seconds)
        assert lanes == new * STARTS
        if generation == 0:
            assert lanes == POPULATION * STARTS
        else:
            assert lanes < POPULATION * STARTS  # at least the elite came from the cache


def test_latency_is_labelled_by_route_template(client: TestClient, database_url: str) -> None:
    job_id = post(client, "/v1/jobs", job(21))
    for _ in range(3):
        assert client.get(f"/v1/jobs/{job_id}", headers=AUTH).status_code == 200
    assert client.get(f"/v1/jobs/{'0' * 32}", headers=AUTH).status_code == 404
    assert client.get("/no/such/path", headers=AUTH).status_code == 404
    assert client.get("/static/main.js").status_code == 200
    assert client.request("BREW", "/v1/jobs", headers=AUTH).status_code == 405
    samples = scrape(client)
    count = "slipevo_http_request_duration_seconds_count"
    assert value(samples, count, method="POST", route="/v1/jobs", status="201") == 1
    assert value(samples, count, method="GET", route="/v1/jobs/{job_id}", status="200") == 3
    assert value(samples, count, method="GET", route="/v1/jobs/{job_id}", status="404") == 1
    assert value(samples, count, method="GET", route=UNMATCHED, status="404") == 1
    assert value(samples, count, method="GET", route="/static/{path}", status="200") == 1
    assert value(samples, count, method="other", route="/v1/jobs", status="405") == 1
    routes = {v for (name, labels), _ in samples.items() if name == count
              for key, v in labels if key == "route"}  # fmt: skip
    assert all(job_id not in route and "0" * 32 not in route for route in routes), routes
    again = scrape(client)  # the first scrape is in the second
    assert value(again, count, method="GET", route="/metrics", status="200") == 1


def test_the_token_guards_it_unless_metrics_are_open(database_url: str) -> None:
    with TestClient(create_app(settings_for(database_url))) as client:
        assert client.get("/metrics").status_code == 401
        wrong = client.get("/metrics", headers={"Authorization": "Bearer wrong"})
        assert wrong.status_code == 401 and wrong.headers["www-authenticate"] == "Bearer"
        assert client.get("/metrics", headers=AUTH).status_code == 200
    with TestClient(create_app(settings_for(database_url, metrics_open=True))) as client:
        opened = client.get("/metrics")
        assert opened.status_code == 200 and "slipevo_jobs" in opened.text
        assert client.get("/v1/jobs").status_code == 401  # only /metrics is open


def test_the_figures_are_cached_for_the_setting(database_url: str) -> None:
    """A job created just after a scrape shows once the cache is older than the setting; at
    once in an app whose cache is 0. (The job comes from the store, in milliseconds: the check
    of the cached figures comes long before the cache expires.)"""

    def queued(client: TestClient) -> float:
        return value(scrape(client), "slipevo_jobs", status="queued", kind="evolution")

    cache = 1.5
    cached = create_app(settings_for(database_url, metrics_cache_seconds=cache))
    fresh = create_app(settings_for(database_url))
    with TestClient(cached) as client, TestClient(fresh) as other:
        before = time.monotonic()
        assert queued(client) == 0  # the figures are read in this scrape
        after = time.monotonic()
        client.app.state.store.create_job(small_settings())  # type: ignore[attr-defined]
        assert queued(client) == 0  # still the cached figures
        assert time.monotonic() - before < cache  # (else the line above proved nothing)
        assert queued(other) == 1  # cache 0: every scrape reads the database
        time.sleep(max(0.0, after + cache - time.monotonic()) + 0.05)
        assert queued(client) == 1
        # each app has its own registry: one's requests are not in the other's
        post(other, "/v1/jobs", job(31))
        count = "slipevo_http_request_duration_seconds_count"
        posts = (count, frozenset({"method": "POST", "route": "/v1/jobs", "status": "201"}.items()))
        assert posts not in scrape(client) and scrape(other)[posts] == 1


def test_the_workers_alive_are_the_registrys(client: TestClient, database_url: str) -> None:
    """Two registered with a long lease, one of them stopped since, one whose lease ran out."""
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    register = {"host": "h", "pid": 1, "version": "0", "concurrency": 1, "workers": "local"}
    assert value(scrape(client), "slipevo_workers_alive") == 0
    for worker_id, lease in (("up", 3600.0), ("stopped", 3600.0), ("silent", 0.001)):
        store.register_worker(worker_id, lease_seconds=lease, **register)
    assert store.beat_worker("stopped", jobs=[], jobs_finished=0, jobs_failed=0, stopped=True)
    time.sleep(0.05)
    assert value(scrape(client), "slipevo_workers_alive") == 1
    (listed,) = rows(database_url, "SELECT count(*) FROM workers WHERE stopped_at IS NULL")
    assert listed[0] == 2  # "silent" has not stopped: gone by its lease alone
