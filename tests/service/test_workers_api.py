"""``GET /v1/workers`` (SQLite and PostgreSQL): the registry's rows as the API answers them,
alive and gone as of the database's clock (rows written through stores whose clocks are set
back: a worker heard from long ago), the ``gone_within`` window, its bounds and the token."""

from __future__ import annotations

from collections.abc import Iterator
from datetime import datetime, timedelta

import pytest
from fastapi.testclient import TestClient
from subprocesses import upgraded

from service import db
from service.app import create_app
from service.settings import ServiceSettings
from service.store import Store


def past(url: str, seconds: float) -> Store:
    """A store on ``url`` whose clock is ``seconds`` behind the database's."""
    return Store(db.make_engine(url), shift=lambda: timedelta(seconds=-seconds))


def register(store: Store, worker_id: str, *, lease: float = 10.0, stop: bool = False) -> None:
    store.register_worker(
        worker_id,
        host="node-1",
        pid=7,
        version="0.1.0",
        concurrency=4,
        workers="ray",
        lease_seconds=lease,
        ray_cpus=16.0,
    )
    store.beat_worker(worker_id, jobs=["j2", "j1"], jobs_finished=3, jobs_failed=1, stopped=stop)


@pytest.fixture
def client(database_url: str) -> Iterator[TestClient]:
    url = upgraded(database_url)
    for ago, worker_id, stop in (
        (7200, "gone-2h", True),
        (600, "gone-10m", False),
        (0, "alive", False),
    ):
        store = past(url, ago)
        try:
            register(store, worker_id, stop=stop)
        finally:
            store.close()
    with TestClient(create_app(ServiceSettings(database_url=url, api_token="t0k"))) as client:
        client.headers["Authorization"] = "Bearer t0k"
        yield client


def ids(client: TestClient, **params: float) -> list[str]:
    response = client.get("/v1/workers", params=params)
    assert response.status_code == 200, response.text
    return [w["id"] for w in response.json()["data"]]


def test_workers_alive_then_gone_within_the_window(client: TestClient) -> None:
    data = client.get("/v1/workers").json()["data"]
    assert [w["id"] for w in data] == ["alive", "gone-10m"]  # the default window: an hour
    alive, gone = data
    assert alive["state"] == "alive" and alive["gone_at"] is None and alive["stopped_at"] is None
    assert alive["jobs"] == ["j1", "j2"] and alive["jobs_finished"] == 3
    assert alive["jobs_failed"] == 1
    assert {k: alive[k] for k in ("host", "pid", "version", "concurrency", "workers")} == {
        "host": "node-1",
        "pid": 7,
        "version": "0.1.0",
        "concurrency": 4,
        "workers": "ray",
    }
    assert (alive["ray_cpus"], alive["lease_seconds"]) == (16.0, 10.0)
    assert gone["state"] == "gone" and gone["stopped_at"] is None
    heard = datetime.fromisoformat(gone["heartbeat_at"])
    assert datetime.fromisoformat(gone["gone_at"]) == heard + timedelta(seconds=10)
    assert ids(client, gone_within=0) == ["alive"]
    assert ids(client, gone_within=3 * 3600) == ["alive", "gone-10m", "gone-2h"]
    stopped = client.get("/v1/workers", params={"gone_within": 3 * 3600}).json()["data"][2]
    assert stopped["gone_at"] == stopped["stopped_at"] and stopped["jobs"] == []


def test_a_bad_window_is_422_and_the_token_is_needed(client: TestClient) -> None:
    for bad in (-1, "soon", 10**9):
        response = client.get("/v1/workers", params={"gone_within": bad})
        assert response.status_code == 422, bad
        assert response.json()["detail"][0]["loc"] == ["query", "gone_within"]
    assert client.get("/v1/workers", headers={"Authorization": "Bearer no"}).status_code == 401
