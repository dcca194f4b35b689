"""Cheap polling: ETags and 304s on job, job list and analysis reads, long-polls that answer as
soon as the job changes, and figures drawn once per input."""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Callable
from typing import Any

import pytest
from fastapi.testclient import TestClient
from service_helpers import FakeEvaluator, run_queue
from subprocesses import wait_for

from service.api import analyses as analyses_api
from service.api import plots as plots_api
from service.api.polling import SharedReads
from service.store import Store
from worker.ga import initial_state, step
from worker.settings import EvolutionSettings

GRID = {
    "angles": {"min": 60, "max": 80, "count": 3},
    "stiffness": {"min": 10_000, "max": 40_000, "count": 3},
}
JOB = {"mode": "online", "criterion": "success_rate", "generations": 2, "population": 4,
       "grid": GRID, "scenario": {"t_max": 3}}  # fmt: skip
MAP = {"kind": "stability_map", "non_adapting": True, "mode": "online", "grid": GRID,
       "scenario": {"t_max": 3}}  # fmt: skip


@pytest.fixture
def client(sqlite_client: TestClient) -> TestClient:
    return sqlite_client


@pytest.mark.parametrize(("path", "payload"), [("/v1/jobs", JOB), ("/v1/analyses", MAP)])
def test_reads_carry_an_etag_and_answer_304(
    client: TestClient, path: str, payload: dict[str, Any]
) -> None:
    created = client.post(path, json=payload).json()
    first = client.get(f"{path}/{created['id']}")
    etag = first.headers["etag"]
    assert first.status_code == 200 and first.json() == created
    assert first.headers["cache-control"] == "no-cache"
    again = client.get(f"{path}/{created['id']}", headers={"If-None-Match": etag})
    assert again.status_code == 304 and again.content == b"" and again.headers["etag"] == etag
    other = client.get(f"{path}/{created['id']}", headers={"If-None-Match": '"stale"'})
    assert other.status_code == 200 and other.headers["etag"] == etag
    client.post(f"{path}/{created['id']}/cancel")
    changed = client.get(f"{path}/{created['id']}", headers={"If-None-Match": etag})
    assert changed.status_code == 200 and changed.json()["status"] == "cancelled"
    assert changed.headers["etag"] != etag


def test_a_long_poll_answers_as_soon_as_the_job_changes(client: TestClient) -> None:
    job = client.post("/v1/jobs", json=JOB).json()
    url = f"/v1/jobs/{job['id']}"
    etag = client.get(url).headers["etag"]
    start = time.monotonic()
    unchanged = client.get(url, params={"wait": 0.6}, headers={"If-None-Match": etag})
    assert unchanged.status_code == 304 and time.monotonic() - start >= 0.6
    cancelled: list[float] = []  # when the cancel was sent

    def cancel() -> None:
        cancelled.append(time.monotonic())
        client.post(f"{url}/cancel")

    timer = threading.Timer(0.5, cancel)  # the change, while the poll below waits
    timer.start()
    changed = client.get(url, params={"wait": 30}, headers={"If-None-Match": etag})
    answered = time.monotonic()
    timer.join()
    assert changed.status_code == 200 and changed.json()["status"] == "cancelled"
    # after the change, and long before the 30 s it could wait (a check every WAIT_CHECK_SECONDS)
    assert cancelled[0] < answered < cancelled[0] + 10
    assert client.get(url, params={"wait": 61}).status_code == 422


def test_the_job_list_carries_an_etag_and_can_be_long_polled(client: TestClient) -> None:
    """``GET /v1/jobs`` as the dashboard's list follows it: an ETag per page, 304 while the
    page is unchanged, held (``wait``) until a change of its jobs."""
    job = client.post("/v1/jobs", json=JOB).json()
    listing = client.get("/v1/jobs")
    etag = listing.headers["etag"]
    assert listing.status_code == 200 and listing.json()["data"] == [job]
    assert listing.headers["cache-control"] == "no-cache"
    again = client.get("/v1/jobs", headers={"If-None-Match": etag})
    assert again.status_code == 304 and again.content == b"" and again.headers["etag"] == etag
    cancelled = client.get("/v1/jobs", params={"status": "cancelled"}).headers["etag"]
    assert cancelled != etag
    start = time.monotonic()
    unchanged = client.get("/v1/jobs", params={"wait": 1.2}, headers={"If-None-Match": etag})
    assert unchanged.status_code == 304 and time.monotonic() - start >= 1.2
    submit = threading.Timer(0.5, lambda: client.post("/v1/jobs", json=JOB))
    submit.start()
    start = time.monotonic()
    changed = client.get("/v1/jobs", params={"wait": 30}, headers={"If-None-Match": etag})
    took = time.monotonic() - start
    submit.join()
    assert changed.status_code == 200 and changed.json()["count"] == 2
    assert changed.headers["etag"] != etag and 0.4 < took < 5
    # A page the new job is not on is still the same.
    other = client.get(
        "/v1/jobs", params={"status": "cancelled"}, headers={"If-None-Match": cancelled}
    )
    assert other.status_code == 304
    assert client.get("/v1/jobs", params={"wait": 61}).status_code == 422


def counting(monkeypatch: pytest.MonkeyPatch, module: Any, name: str) -> list[object]:
    """Count the calls of ``module.name`` (a figure function)."""
    calls: list[object] = []
    real: Callable[..., bytes] = getattr(module, name)

    def counted(*args: Any, **kwargs: Any) -> bytes:
        calls.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, counted)
    return calls


def test_figures_are_drawn_once_per_input(
    client: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    job = client.post("/v1/jobs", json=JOB).json()
    analysis = client.post("/v1/analyses", json=MAP).json()
    run_queue(client)
    fitness = counting(monkeypatch, plots_api, "fitness_plot")
    job_maps = counting(monkeypatch, plots_api, "analysis_plot")
    maps = counting(monkeypatch, analyses_api, "analysis_plot")
    urls = [
        f"/v1/jobs/{job['id']}/plots/fitness.png",
        f"/v1/jobs/{job['id']}/plots/stability_map.svg",
        f"/v1/analyses/{analysis['id']}/plot.png",
    ]
    for url in urls:
        first = client.get(url)
        assert first.status_code == 200 and first.headers["content-type"].startswith("image/")
        for _ in range(3):
            again = client.get(url)
            assert again.content == first.content and again.headers["etag"] == first.headers["etag"]
        cached = client.get(url, headers={"If-None-Match": first.headers["etag"]})
        assert cached.status_code == 304
    assert (len(fitness), len(job_maps), len(maps)) == (1, 1, 1)
    assert client.get(f"/v1/jobs/{job['id']}/plots/fitness.svg").status_code == 200
    assert len(fitness) == 2  # another format is another figure
    assert client.get(f"/v1/analyses/{analysis['id']}/plot.svg").status_code == 200
    assert len(maps) == 2


def test_the_fitness_curve_is_drawn_again_for_a_new_generation(
    client: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    job = client.post("/v1/jobs", json={**JOB, "generations": 3}).json()
    claim = store.claim_next_job("w", 60)
    assert claim is not None
    settings = EvolutionSettings.from_dict(job["settings"])
    state = initial_state(settings)
    fitness = counting(monkeypatch, plots_api, "fitness_plot")
    url = f"/v1/jobs/{job['id']}/plots/fitness.png"
    images = []
    for _ in range(2):
        state = step(state, settings, FakeEvaluator())
        store.record_generation(claim, settings, state, 60)
        images += [client.get(url).content, client.get(url).content]
        assert store.heartbeat(claim, 60)  # a heartbeat alone changes no figure
        images.append(client.get(url).content)
    assert len(fitness) == 2 and images[0] == images[2] and images[3] == images[5] != images[0]


def test_concurrent_reads_share_a_query_that_has_not_started_yet() -> None:
    """50 polls that arrive together cost one query; a poll that arrives while a query runs
    gets a query that starts after it arrived (never an answer read before it came)."""
    calls: list[float] = []
    started = threading.Event()
    release = threading.Event()

    def query() -> int:
        calls.append(time.monotonic())
        number = len(calls)
        started.set()
        release.wait(10)
        return number

    async def scenario() -> tuple[list[object], object, list[float]]:
        reads = SharedReads()
        together = [asyncio.ensure_future(reads.read("job", query)) for _ in range(50)]
        await asyncio.to_thread(started.wait, 10)  # the first query runs now
        arrived = time.monotonic()
        late = asyncio.ensure_future(reads.read("job", query))
        # its own query begins while the first one is still held (not after it, not shared)
        await asyncio.to_thread(wait_for, lambda: len(calls) == 2, 10)
        release.set()
        return await asyncio.gather(*together), await late, [arrived]

    first, late, (arrived,) = asyncio.run(scenario())
    assert first == [1] * 50  # one query for the 50
    assert late == 2 and calls[1] >= arrived  # its own query, begun after it arrived


def test_a_failed_shared_read_fails_every_request_that_shared_it() -> None:
    def query() -> int:
        raise LookupError("no such job")

    async def scenario() -> list[BaseException | object]:
        reads = SharedReads()
        waits = [reads.read("job", query) for _ in range(3)]
        return await asyncio.gather(*waits, return_exceptions=True)

    assert [type(result) for result in asyncio.run(scenario())] == [LookupError] * 3
