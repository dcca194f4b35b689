"""Bounded work: the work budget shown with every job and analysis, the limit's 422 naming the
estimate and the limit, paper-scale experiments accepted, and dt bounded in SPEC terms."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from subprocesses import upgraded

import sim
from service.app import create_app
from service.settings import ServiceSettings

GENOME = [0, 1, 0, 0.927211, 0.3963, 0, 1, 1, 0.0400397, 0.718711]
#: SPEC's paper-scale offline evolution: every default (50 genomes, 40 × 40 starts, 100
#: generations, t_max 100 s, dt 1 ms, up to 100 episodes): 8.0032e13 lane-steps.
PAPER_OFFLINE = {"mode": "offline", "criterion": "success_rate", "generations": 100}
PAPER_OFFLINE_LANE_STEPS = (50 * 1600 * 100 + 2 * 1600) * 100 * 100_000
#: The largest evolution the schema's per-field limits allow at dt 1 ms: about 13 CPU-years.
HUGE = {
    "mode": "offline",
    "criterion": "success_rate",
    "generations": 1000,
    "population": 500,
    "grid": {
        "angles": {"min": 20, "max": 90, "count": 200},
        "stiffness": {"min": 2000, "max": 80_000, "count": 200},
    },
    "scenario": {"t_max": 1000, "dt": 0.001},
}


@pytest.fixture
def client(sqlite_client: TestClient) -> TestClient:
    return sqlite_client


def test_paper_scale_experiments_fit_the_default_and_ten_of_them_do_not(
    client: TestClient,
) -> None:
    """The default budget is sized to the paper's own work: a paper-scale offline evolution and
    its analyses fit; ten paper-scale offline evolutions in one request, or the two-hour step
    sweep of issue 23, do not."""
    assert PAPER_OFFLINE_LANE_STEPS <= ServiceSettings().max_lane_steps < 10 * 8e13
    for mode in ("offline", "online"):
        response = client.post("/v1/jobs", json={**PAPER_OFFLINE, "mode": mode})
        assert response.status_code == 201, response.text
    sweep = {"kind": "step_sweep", "genome": GENOME, "mode": "offline"}
    sweep["step_heights"] = [h / 10 for h in range(-20, 20)]  # 40 heights, the most allowed
    assert client.post("/v1/analyses", json=sweep).status_code == 201
    for kind in ("stability_map", "ablation"):
        analysis = {"kind": kind, "genome": GENOME, "mode": "offline"}
        assert client.post("/v1/analyses", json=analysis).status_code == 201
    tenfold = {**PAPER_OFFLINE, "generations": 1000}  # 10 × the paper's generations
    assert refusal(client.post("/v1/jobs", json=tenfold))["ctx"]["lane_steps"] > 8e14
    hours = {"kind": "step_sweep", "genome": GENOME, "mode": "online", "grid": HUGE["grid"]}
    hours |= {"step_heights": [0.1] * 40, "scenario": {"t_max": 1000, "dt": 1e-5}}
    assert refusal(client.post("/v1/analyses", json=hours))["ctx"]["lane_steps"] == 3.2e14


def test_the_budget_is_in_the_public_record(client: TestClient) -> None:
    job = client.post("/v1/jobs", json=PAPER_OFFLINE).json()
    assert job["budget"]["lane_steps"] == PAPER_OFFLINE_LANE_STEPS
    assert job["budget"]["lanes"] == 50 * 1600 * 100 + 3200
    assert job["budget"]["steps_per_lane"] == 100 * 100_000
    assert job["budget"]["lanes_per_call"] == min(50 * 1600, sim.LANES_PER_CALL)
    assert job["budget"]["bytes_per_call"] > 0
    assert client.get(f"/v1/jobs/{job['id']}").json()["budget"] == job["budget"]
    assert client.get("/v1/jobs").json()["data"][0]["budget"] == job["budget"]
    analysis = client.post(
        "/v1/analyses", json={"kind": "ablation", "genome": GENOME, "mode": "online"}
    ).json()
    assert analysis["budget"]["lane_steps"] == 4 * 1600 * 100_000  # four variants, 100 s
    assert client.get("/v1/analyses").json()["data"][0]["budget"] == analysis["budget"]


def refusal(response: Any) -> dict[str, Any]:
    assert response.status_code == 422, response.text
    (error,) = response.json()["detail"]
    return dict(error)


def test_work_over_the_limit_is_refused_naming_the_estimate_and_the_limit(
    client: TestClient,
) -> None:
    error = refusal(client.post("/v1/jobs", json=HUGE))
    estimate = (1000 * 500 * 40_000 + 2 * 40_000) * 100 * 1_000_000  # 2.0e18
    assert error["loc"] == ["body"]
    assert error["ctx"] == {"lane_steps": estimate, "limit": 1e14}
    assert "2e+18 lane-steps" in error["msg"] and "the limit is 1e+14" in error["msg"]
    assert "SLIPEVO_MAX_LANE_STEPS" in error["msg"]
    sweep = {"kind": "step_sweep", "genome": GENOME, "mode": "offline", "grid": HUGE["grid"]}
    sweep |= {"step_heights": [0.0] * 40, "scenario": {"t_max": 1000, "dt": 1e-4}}
    error = refusal(client.post("/v1/analyses", json=sweep))
    assert error["ctx"]["lane_steps"] == 80 * 40_000 * 100 * 10_000_000  # 3.2e15
    assert client.get("/v1/jobs").json()["count"] == 0
    assert client.get("/v1/analyses").json()["count"] == 0


def test_the_limit_is_a_setting(tmp_path: Path) -> None:
    url = upgraded(f"sqlite:///{tmp_path / 'l.db'}")
    settings = ServiceSettings(database_url=url, max_lane_steps=1e9)
    small = {"mode": "online", "criterion": "success_rate", "generations": 1, "population": 4}
    small["grid"] = {"angles": {"count": 5}, "stiffness": {"count": 5}}  # 100 + 50 lanes
    with TestClient(create_app(settings)) as client:
        assert client.post("/v1/jobs", json=small).status_code == 201  # 1.5e7 lane-steps
        error = refusal(client.post("/v1/jobs", json={**small, "generations": 1000}))
        assert error["ctx"]["limit"] == 1e9


@pytest.mark.parametrize("dt", [1e-9, 5e-324, 9.99e-6])
def test_dt_is_not_below_1e_5_s(client: TestClient, dt: float) -> None:
    job = {**PAPER_OFFLINE, "generations": 1, "scenario": {"dt": dt}}
    error = refusal(client.post("/v1/jobs", json=job))
    assert error["loc"] == ["body", "scenario", "dt"] and "0.00001" in error["msg"]
    analysis = {"kind": "stability_map", "non_adapting": True, "mode": "online"}
    error = refusal(client.post("/v1/analyses", json={**analysis, "scenario": {"dt": dt}}))
    assert error["loc"] == ["body", "scenario", "dt"]


def test_dt_of_1e_5_s_is_accepted_where_the_budget_allows(client: TestClient) -> None:
    small = {"mode": "online", "criterion": "success_rate", "generations": 2, "population": 4}
    response = client.post("/v1/jobs", json={**small, "scenario": {"dt": 1e-5, "t_max": 10}})
    assert response.status_code == 201, response.text
    assert response.json()["budget"]["steps_per_lane"] == 1_000_000
