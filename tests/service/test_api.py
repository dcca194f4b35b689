"""API contract: every endpoint under /v1, its errors (404, 409, 422, 401) and its limits."""

from __future__ import annotations

import copy
import csv
import io
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from subprocesses import upgraded

import sim
from service.app import create_app
from service.jobworker import JobWorker
from service.settings import ServiceSettings
from service.store import Store
from worker.ga import evolve
from worker.run import best_record, evaluator_for
from worker.settings import EvolutionSettings

SMALL: dict[str, Any] = {
    "mode": "online",
    "criterion": "success_rate",
    "generations": 2,
    "population": 6,
    "seed": 11,
    "grid": {
        "angles": {"min": 60, "max": 80, "count": 4},
        "stiffness": {"min": 10_000, "max": 40_000, "count": 4},
    },
    "scenario": {"t_max": 5},
}


def body(**changes: Any) -> dict[str, Any]:
    """SMALL with top-level ``changes``."""
    out = copy.deepcopy(SMALL)
    out.update(changes)
    return out


def service_settings(tmp_path: Path, **extra: Any) -> ServiceSettings:
    return ServiceSettings(database_url=upgraded(f"sqlite:///{tmp_path / 'api.db'}"), **extra)


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    with TestClient(create_app(service_settings(tmp_path))) as test_client:
        yield test_client


def run_queue(client: TestClient) -> None:
    """Run every queued job in this process (local evaluation)."""
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    JobWorker(store, ServiceSettings(), workers="local").run(until_idle=True)


def submit(client: TestClient, payload: dict[str, Any] | None = None) -> dict[str, Any]:
    response = client.post("/v1/jobs", json=payload or SMALL)
    assert response.status_code == 201, response.text
    return response.json()


def test_openapi_lists_every_endpoint(client: TestClient) -> None:
    assert client.get("/docs").status_code == 200
    paths = client.get("/openapi.json").json()["paths"]
    assert set(paths) == {
        "/v1/jobs",
        "/v1/jobs/{job_id}",
        "/v1/jobs/{job_id}/cancel",
        "/v1/jobs/{job_id}/generations",
        "/v1/jobs/{job_id}/best",
        "/v1/jobs/{job_id}/plots/{name}.{fmt}",
        "/v1/analyses",
        "/v1/analyses/{analysis_id}",
        "/v1/analyses/{analysis_id}/cancel",
        "/v1/analyses/{analysis_id}/plot.{fmt}",
        "/v1/studies",
        "/v1/studies/{study_id}",
        "/v1/studies/{study_id}/cancel",
        "/v1/studies/{study_id}/summary",
        "/v1/studies/{study_id}/plots/{name}",
        "/v1/genomes",
        "/v1/defaults",
        "/v1/me",
        "/healthz",
    }
    status_enum = client.get("/openapi.json").json()["components"]["schemas"]["JobStatus"]
    assert status_enum["enum"] == ["queued", "running", "succeeded", "failed", "cancelled"]


def test_healthz(client: TestClient) -> None:
    response = client.get("/healthz")
    assert response.status_code == 200  # no embedded worker: its workers run elsewhere
    assert response.json() == {"status": "ok", "database": "ok", "worker": "none"}


def test_submit_returns_the_queued_job(client: TestClient) -> None:
    response = client.post("/v1/jobs", json=body(name="first", priority=2))
    assert response.status_code == 201
    job = response.json()
    assert isinstance(job["id"], str) and job["id"]
    assert response.headers["location"].endswith(f"/v1/jobs/{job['id']}")
    assert job["status"] == "queued" and job["name"] == "first" and job["priority"] == 2
    assert job["progress"] == {"generation": 0, "total": 2}
    assert job["best"] is None and job["attempts"] == [] and job["error"] is None
    assert job["created_at"] and job["started_at"] is None and job["finished_at"] is None
    settings = EvolutionSettings.from_dict(job["settings"])
    assert settings.grid == sim.Grid(sim.Axis(60, 80, 4), sim.Axis(10_000, 40_000, 4))
    assert settings.scenario == sim.Scenario(t_max=5)
    assert (settings.population, settings.seed, settings.generations) == (6, 11, 2)
    assert client.get(f"/v1/jobs/{job['id']}").json() == job


def test_defaults_are_specs(client: TestClient) -> None:
    job = submit(client, {"mode": "offline", "criterion": "recovery_time", "generations": 1})
    settings = EvolutionSettings.from_dict(job["settings"])
    assert settings.grid == sim.Grid() and settings.scenario == sim.Scenario()
    assert (settings.population, settings.seed, job["priority"]) == (50, 0, 0)
    assert (job["mode"], job["criterion"]) == ("offline", "recovery_time")


def nested(path: tuple[str, ...], value: Any) -> dict[str, Any]:
    out = body()
    target = out
    for key in path[:-1]:
        target = target.setdefault(key, {})
    target[path[-1]] = value
    return out


@pytest.mark.parametrize(
    ("path", "value"),
    [
        (("generations",), 0),
        (("generations",), 1001),
        (("population",), 3),
        (("population",), 501),
        (("seed",), -1),
        (("mode",), "sideways"),
        (("criterion",), "speed"),
        (("priority",), 10_000),
        (("name",), "x" * 201),
        (("grid", "angles", "count"), 201),
        (("grid", "stiffness", "count"), 0),
        (("grid", "angles", "max"), 95),
        (("grid", "stiffness", "min"), -5),
        (("scenario", "t_max"), 0),
        (("scenario", "t_max"), 1000.5),
        (("scenario", "dt"), 0),
        (("scenario", "dt"), 0.02),
        (("scenario", "step_time"), -1),
        (("scenario", "wind"), 3),
        (("colour",), "red"),
    ],
)
def test_limits_are_refused_naming_the_field(
    client: TestClient, path: tuple[str, ...], value: Any
) -> None:
    response = client.post("/v1/jobs", json=nested(path, value))
    assert response.status_code == 422
    (error,) = response.json()["detail"]
    assert tuple(error["loc"]) == ("body", *path) and error["msg"]
    assert client.get("/v1/jobs").json()["count"] == 0


def test_missing_required_fields_and_a_reversed_axis(client: TestClient) -> None:
    response = client.post("/v1/jobs", json={"criterion": "success_rate"})
    assert response.status_code == 422
    missing = {tuple(e["loc"]) for e in response.json()["detail"]}
    assert missing == {("body", "mode"), ("body", "generations")}
    reversed_axis = nested(("grid", "angles"), {"min": 80, "max": 60, "count": 4})
    (error,) = client.post("/v1/jobs", json=reversed_axis).json()["detail"]
    assert tuple(error["loc"]) == ("body", "grid", "angles") and "max must exceed" in error["msg"]


def test_idempotency_key(client: TestClient) -> None:
    headers = {"Idempotency-Key": "order-66"}
    first = client.post("/v1/jobs", json=SMALL, headers=headers)
    again = client.post("/v1/jobs", json=SMALL, headers=headers)
    assert first.status_code == again.status_code == 201
    assert again.json()["id"] == first.json()["id"]
    assert again.headers["idempotent-replayed"] == "true"
    assert "idempotent-replayed" not in first.headers
    other = client.post("/v1/jobs", json=body(seed=12), headers=headers)
    assert other.status_code == 422  # a list of reasons, as every 422 (the schema says so)
    (error,) = other.json()["detail"]
    assert error["loc"] == ["header", "idempotency-key"] and "order-66" in error["msg"]
    unkeyed = client.post("/v1/jobs", json=SMALL)
    assert unkeyed.json()["id"] != first.json()["id"]
    assert client.get("/v1/jobs").json()["count"] == 2


def test_list_filters_and_pages(client: TestClient) -> None:
    ids = [submit(client, body(mode=mode))["id"] for mode in ("online", "offline", "online")]
    client.post(f"/v1/jobs/{ids[0]}/cancel")
    listing = client.get("/v1/jobs").json()
    assert listing["count"] == 3 and [j["id"] for j in listing["data"]] == ids[::-1]
    assert (listing["offset"], listing["limit"]) == (0, 50)
    online = client.get("/v1/jobs", params={"mode": "online"}).json()
    assert [j["id"] for j in online["data"]] == [ids[2], ids[0]]
    cancelled = client.get("/v1/jobs", params={"status": "cancelled"}).json()
    assert [j["id"] for j in cancelled["data"]] == [ids[0]]
    page = client.get("/v1/jobs", params={"offset": 1, "limit": 1}).json()
    assert page["count"] == 3 and [j["id"] for j in page["data"]] == [ids[1]]
    queued_online = client.get("/v1/jobs", params={"status": "queued", "mode": "online"})
    assert [j["id"] for j in queued_online.json()["data"]] == [ids[2]]
    for bad in ({"status": "asleep"}, {"mode": "x"}, {"limit": 0}, {"limit": 201}, {"offset": -1}):
        response = client.get("/v1/jobs", params=bad)
        assert response.status_code == 422
        assert response.json()["detail"][0]["loc"] == ["query", next(iter(bad))]


@pytest.mark.parametrize(
    ("method", "path"),
    [
        ("get", "/v1/jobs/{}"),
        ("post", "/v1/jobs/{}/cancel"),
        ("get", "/v1/jobs/{}/generations"),
        ("get", "/v1/jobs/{}/best"),
    ],
)
def test_unknown_job_is_404(client: TestClient, method: str, path: str) -> None:
    response = client.request(method, path.format("0" * 32))
    assert response.status_code == 404 and "0" * 32 in response.json()["detail"]


def test_cancel(client: TestClient) -> None:
    queued, running = submit(client)["id"], submit(client)["id"]
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    response = client.post(f"/v1/jobs/{queued}/cancel")
    assert response.status_code == 200 and response.json()["status"] == "cancelled"
    assert response.json()["finished_at"] is not None
    claim = store.claim_next_job("w", 60)
    assert claim is not None and claim.job.id == running
    response = client.post(f"/v1/jobs/{running}/cancel")
    assert response.status_code == 200
    assert response.json()["status"] == "running" and response.json()["cancel_requested"]
    again = client.post(f"/v1/jobs/{queued}/cancel")
    assert again.status_code == 409 and "cancelled" in again.json()["detail"]


def test_best_before_any_generation_is_404(client: TestClient) -> None:
    job = submit(client)
    response = client.get(f"/v1/jobs/{job['id']}/best")
    assert response.status_code == 404 and "no generation" in response.json()["detail"]
    assert client.get(f"/v1/jobs/{job['id']}/generations").json()["data"] == []


def test_a_finished_job_its_generations_and_best(client: TestClient) -> None:
    job_id = submit(client)["id"]
    run_queue(client)
    job = client.get(f"/v1/jobs/{job_id}").json()
    assert job["status"] == "succeeded" and job["progress"] == {"generation": 2, "total": 2}
    assert [a["outcome"] for a in job["attempts"]] == ["succeeded"]
    assert job["started_at"] and job["finished_at"]
    settings = EvolutionSettings.from_dict(job["settings"])
    with evaluator_for(settings, "local") as evaluator:
        final = evolve(settings, evaluator)
    expected = best_record(settings, final).model_dump(mode="json")

    best = client.get(f"/v1/jobs/{job_id}/best").json()
    assert best.pop("job_id") == job_id and best.pop("status") == "succeeded"
    assert best == expected
    assert job["best"]["genome"] == expected["genome"]

    generations = client.get(f"/v1/jobs/{job_id}/generations").json()
    assert generations["count"] == 2 and generations["job_id"] == job_id
    for got, stats in zip(generations["data"], final.history, strict=True):
        assert got["generation"] == stats.generation and got["attempt"] == 1
        assert got["best_genome"] == stats.best_genome
        assert got["best_success_rate"] == stats.best_success_rate
        assert got["mean_success_rate"] == stats.mean_success_rate
        assert got["median_success_rate"] == stats.median_success_rate
        assert got["mean_mean_recovery"] == stats.mean_mean_recovery
        assert got["median_mean_recovery"] == stats.median_mean_recovery

    response = client.get(f"/v1/jobs/{job_id}/best", params={"format": "csv"})
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/csv")
    (row,) = list(csv.DictReader(io.StringIO(response.text)))
    assert [float(row[f"gene_{i}"]) for i in range(1, 11)] == expected["genome"]
    assert float(row["success_rate"]) == expected["success_rate"]
    assert float(row["mean_recovery"]) == expected["mean_recovery"]
    assert row["rendering"] == expected["rendering"] and row["job_id"] == job_id
    assert client.get(f"/v1/jobs/{job_id}/best", params={"format": "xml"}).status_code == 422
    assert client.post(f"/v1/jobs/{job_id}/cancel").status_code == 409


def test_best_genomes_across_jobs(client: TestClient) -> None:
    online = [submit(client, body(seed=s))["id"] for s in (1, 2)]
    offline = submit(client, body(mode="offline", generations=1))["id"]
    run_queue(client)
    response = client.get("/v1/genomes", params={"mode": "online", "limit": 100})
    assert response.status_code == 200
    data = response.json()["data"]
    assert data and {g["job_id"] for g in data} == set(online)
    assert {g["mode"] for g in data} == {"online"} and response.json()["count"] == len(data)
    keys = [(-g["success_rate"], g["mean_recovery"]) for g in data]
    assert keys == sorted(keys)
    top = data[0]
    assert (
        top["rendering"] == sim.genome.render(top["genome"]) and top["recovery_unit"] == "seconds"
    )
    fastest = client.get("/v1/genomes", params={"criterion": "recovery_time", "limit": 3}).json()
    assert len(fastest["data"]) == 3
    everything = client.get("/v1/genomes", params={"criterion": "recovery_time", "limit": 100})
    keys = [(g["mean_recovery"], -g["success_rate"]) for g in everything.json()["data"]]
    assert keys == sorted(keys)
    offline_only = client.get("/v1/genomes", params={"mode": "offline"}).json()["data"]
    assert {g["job_id"] for g in offline_only} == {offline}
    assert {g["recovery_unit"] for g in offline_only} == {"episodes"}
    for bad in ({"limit": 0}, {"limit": 101}, {"criterion": "beauty"}, {"mode": "both"}):
        assert client.get("/v1/genomes", params=bad).status_code == 422


def test_bearer_token(tmp_path: Path) -> None:
    settings = service_settings(tmp_path, api_token="s3cret")
    with TestClient(create_app(settings)) as client:
        assert client.get("/healthz").status_code == 200
        for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": "Basic s3cret"}):
            for method, path in (("get", "/v1/jobs"), ("post", "/v1/jobs"), ("get", "/v1/genomes")):
                response = client.request(method, path, headers=headers, json=SMALL)
                assert response.status_code == 401, (headers, path)
                assert response.headers["www-authenticate"] == "Bearer"
        good = {"Authorization": "Bearer s3cret"}
        assert client.post("/v1/jobs", json=SMALL, headers=good).status_code == 201
        assert client.get("/v1/jobs", headers=good).json()["count"] == 1
