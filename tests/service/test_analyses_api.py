"""The analyses resource and the figures endpoints, through the real app and job worker."""

from __future__ import annotations

import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from subprocesses import upgraded

import sim
from service.app import create_app
from service.jobworker import JobWorker
from service.settings import ServiceSettings
from service.store import Store

GENOME = [0, 1, 0, 0.927211, 0.3963, 0, 1, 1, 0.0400397, 0.718711]
GRID = {
    "angles": {"min": 60, "max": 80, "count": 4},
    "stiffness": {"min": 10_000, "max": 40_000, "count": 4},
}
SIM_GRID = sim.Grid(sim.Axis(60, 80, 4), sim.Axis(10_000, 40_000, 4))
MAP = {"kind": "stability_map", "genome": GENOME, "mode": "online", "grid": GRID,
       "scenario": {"t_max": 5}}  # fmt: skip
JOB = {"mode": "online", "criterion": "success_rate", "generations": 2, "population": 6,
       "seed": 4, "grid": GRID, "scenario": {"t_max": 5}}  # fmt: skip


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    settings = ServiceSettings(database_url=upgraded(f"sqlite:///{tmp_path / 'api.db'}"))
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def run_queue(client: TestClient) -> None:
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    JobWorker(store, ServiceSettings(), workers="local").run(until_idle=True)


def post(client: TestClient, payload: dict[str, Any], path: str = "/v1/analyses") -> Any:
    response = client.post(path, json=payload)
    assert response.status_code == 201, response.text
    return response.json()


def png_size(image: bytes) -> tuple[int, int]:
    assert image[:8] == b"\x89PNG\r\n\x1a\n" and image[12:16] == b"IHDR"
    width, height = struct.unpack(">II", image[16:24])
    return width, height


def test_an_analysis_is_queued_run_and_read_back(client: TestClient) -> None:
    created = post(client, MAP)
    assert created["status"] == "queued" and created["result"] is None
    assert created["kind"] == "stability_map" and created["rendering"].startswith("angle:")
    run_queue(client)
    done = client.get(f"/v1/analyses/{created['id']}").json()
    assert done["status"] == "succeeded"
    expected = sim.evaluate(GENOME, "online", grid=SIM_GRID, scenario=sim.Scenario(t_max=5))
    assert np.array_equal(done["result"]["success"], expected.success[0])
    assert done["result"]["success_rate"] == expected.success_rate[0]
    listed = client.get("/v1/analyses").json()
    assert listed["count"] == 1 and "result" not in listed["data"][0]
    assert client.get("/v1/jobs").json()["count"] == 0  # analyses are not evolution jobs
    assert client.get(f"/v1/jobs/{created['id']}").status_code == 404


def test_every_kind_runs_and_plots(client: TestClient) -> None:
    kinds = [
        MAP,
        {**MAP, "kind": "ablation"},
        {**MAP, "kind": "step_sweep", "step_heights": [-0.5, 0]},
        {**MAP, "kind": "trajectory", "starts": [[70, 20_000]]},
        {**MAP, "genome": None, "non_adapting": True, "mode": "offline"},
    ]
    ids = [post(client, payload)["id"] for payload in kinds]
    assert client.get(f"/v1/analyses/{ids[0]}/plot.png").status_code == 404  # not run yet
    run_queue(client)
    for analysis_id in ids:
        assert client.get(f"/v1/analyses/{analysis_id}").json()["status"] == "succeeded"
        png = client.get(f"/v1/analyses/{analysis_id}/plot.png")
        assert png.status_code == 200 and png.headers["content-type"] == "image/png"
        assert png_size(png.content) == (900, 600)
        svg = client.get(f"/v1/analyses/{analysis_id}/plot.svg")
        assert svg.headers["content-type"].startswith("image/svg+xml") and b"<svg" in svg.content


def test_an_analysis_of_a_jobs_best_takes_the_jobs_settings(client: TestClient) -> None:
    job = post(client, JOB, "/v1/jobs")
    response = client.post("/v1/analyses", json={"kind": "ablation", "job_id": job["id"]})
    assert response.status_code == 422 and "has not evaluated" in response.text
    run_queue(client)
    best = client.get(f"/v1/jobs/{job['id']}/best").json()
    analysis = post(client, {"kind": "ablation", "job_id": job["id"]})
    assert analysis["genome"] == best["genome"] and analysis["mode"] == "online"
    assert analysis["spec"]["grid"]["angles"] == GRID["angles"]
    assert analysis["spec"]["scenario"]["t_max"] == 5
    run_queue(client)
    result = client.get(f"/v1/analyses/{analysis['id']}").json()["result"]
    both = result["variants"][0]
    assert both["adapt"] == "both" and both["success_rate"] == best["success_rate"]
    assert both["mean_recovery"] == best["mean_recovery"]


def test_a_succeeded_job_has_its_fitness_curve_and_the_map_of_its_best(client: TestClient) -> None:
    job = post(client, JOB, "/v1/jobs")
    for name in ("fitness", "stability_map"):
        assert client.get(f"/v1/jobs/{job['id']}/plots/{name}.png").status_code == 404
    run_queue(client)
    best = client.get(f"/v1/jobs/{job['id']}/best").json()
    for name in ("fitness", "stability_map"):
        png = client.get(f"/v1/jobs/{job['id']}/plots/{name}.png")
        assert png.status_code == 200 and png_size(png.content) == (900, 600)
        svg = client.get(f"/v1/jobs/{job['id']}/plots/{name}.svg")
        assert svg.status_code == 200 and b"<svg" in svg.content
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    result = store.get_job(job["id"]).result
    assert result is not None and result["kind"] == "stability_map"
    assert result["genome"] == best["genome"] and result["success_rate"] == best["success_rate"]
    assert client.get(f"/v1/jobs/{job['id']}/plots/nope.png").status_code == 422
    assert client.get(f"/v1/jobs/{job['id']}/plots/fitness.gif").status_code == 422


@pytest.mark.parametrize(
    ("payload", "field", "reason"),
    [
        ({**MAP, "genome": GENOME[:9]}, "genome", "Field required"),
        (
            {**MAP, "genome": [*GENOME[:3], 1.5, *GENOME[4:]]},
            "genome",
            "less than or equal to 0.99",
        ),
        ({**MAP, "genome": [0.5, *GENOME[1:]]}, "genome", "Input should be 0 or 1"),
        ({**MAP, "kind": "step_sweep"}, "body", "step_heights is required"),
        ({**MAP, "kind": "step_sweep", "step_heights": []}, "step_heights", "at least 1"),
        ({**MAP, "kind": "trajectory", "starts": [[70, 20_000, 1]]}, "starts", "at most 2"),
        ({**MAP, "kind": "trajectory", "starts": [[95, 20_000]]}, "starts", "or equal to 90"),
        ({**MAP, "job_id": "abc"}, "body", "exactly one of"),
        ({"kind": "ablation", "genome": GENOME}, "body", "mode is required"),
        ({"kind": "ablation", "job_id": "missing"}, "job_id", "no evolution job"),
        ({**MAP, "kind": "nope"}, "kind", "Input should be"),
    ],
)
def test_bad_requests_are_refused_with_the_field_and_the_reason(
    client: TestClient, payload: dict[str, Any], field: str, reason: str
) -> None:
    response = client.post("/v1/analyses", json=payload)
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]  # a list, also for the spec's own checks
    assert any(field in map(str, d["loc"]) and reason in d["msg"] for d in detail), detail
