"""Terrain sets through the service: a job over several step heights, its per-terrain figures
stored and served (generations, the best as JSON and CSV, genomes) and equal to ``sim.evaluate``
of the genome on each terrain alone; the request's exclusivity and bounds (422 bodies); rows
from before terrain sets read as their job's one terrain."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from small import SMALL_GRID
from sqlalchemy import update

import sim
from service.api.jobs import CSV_LIST_SEPARATOR
from service.app import create_app
from service.jobworker import JobWorker
from service.models import GenomeRow
from service.records import JobStatus
from service.settings import ServiceSettings
from service.store import Store
from worker.settings import EvolutionSettings

HEIGHTS = [0.0, -0.5, 0.1]
SCENARIO = {"t_max": 5.0, "step_time": 2.0, "step_heights": HEIGHTS}
GRID = {
    axis: {"min": getattr(SMALL_GRID, axis).min, "max": getattr(SMALL_GRID, axis).max, "count": 4}
    for axis in ("angles", "stiffness")
}
JOB = {"mode": "online", "criterion": "success_rate", "generations": 2, "population": 4,
       "seed": 5, "grid": GRID, "scenario": SCENARIO}  # fmt: skip
SERVICE = ServiceSettings(lease_seconds=30, heartbeat_seconds=0.05, poll_seconds=0.01)


@pytest.fixture
def client(database_url: str, store: Store) -> Iterator[TestClient]:
    """The app on the store's (upgraded) database."""
    with TestClient(create_app(ServiceSettings(database_url=database_url))) as test_client:
        yield test_client


def _alone(genome: list[float], height: float, settings: EvolutionSettings) -> tuple[float, float]:
    """(success rate, mean recovery) of ``genome`` on one terrain alone."""
    ev = sim.evaluate(
        np.array(genome), settings.mode, grid=settings.grid,
        scenario=settings.scenario.on_terrain(height), rules=settings.rules,
    )  # fmt: skip
    return float(ev.success_rate[0]), float(ev.mean_recovery[0])


def _figures(terrains: list[dict[str, Any]]) -> list[tuple[float, float, float]]:
    return [(t["step_height"], t["success_rate"], t["mean_recovery"]) for t in terrains]


@pytest.mark.parametrize("aggregate", ["mean", "min"])
def test_a_terrain_set_job_serves_each_terrain_as_sim_evaluate_alone(
    client: TestClient, store: Store, aggregate: str
) -> None:
    created = client.post("/v1/jobs", json={**JOB, "aggregate": aggregate})
    assert created.status_code == 201, created.text
    job_id = created.json()["id"]
    assert created.json()["settings"].get("aggregate", "mean") == aggregate  # left out at mean
    JobWorker(store, SERVICE, workers="local").run(until_idle=True)
    assert store.get_job(job_id).status == JobStatus.SUCCEEDED
    settings = EvolutionSettings.from_dict(store.get_job(job_id).settings)
    assert settings.scenario.step_heights == tuple(HEIGHTS)

    best = client.get(f"/v1/jobs/{job_id}/best").json()
    expected = [(h, *_alone(best["genome"], h, settings)) for h in HEIGHTS]
    assert _figures(best["terrains"]) == expected
    if aggregate == "min":
        worst = min(expected, key=lambda f: (f[1], -f[2]))
        assert (best["success_rate"], best["mean_recovery"]) == worst[1:]
    else:
        assert best["success_rate"] == pytest.approx(np.mean([f[1] for f in expected]))

    table = list(csv.DictReader(io.StringIO(client.get(f"/v1/jobs/{job_id}/best?format=csv").text)))
    assert len(table) == 1 and table[0]["aggregate"] == aggregate
    cells = [table[0][f"terrain_{c}"].split(CSV_LIST_SEPARATOR)
             for c in ("step_heights", "success_rates", "mean_recoveries")]  # fmt: skip
    assert [tuple(float(v) for v in row) for row in zip(*cells, strict=True)] == expected

    generations = client.get(f"/v1/jobs/{job_id}/generations").json()["data"]
    assert len(generations) == 2
    for generation in generations:
        genome = generation["best_genome"]
        assert _figures(generation["terrains"]) == [
            (h, *_alone(genome, h, settings)) for h in HEIGHTS
        ]

    genomes = client.get("/v1/genomes", params={"limit": 3}).json()["data"]
    assert genomes
    for found in genomes:
        assert _figures(found["terrains"]) == [
            (h, *_alone(found["genome"], h, settings)) for h in HEIGHTS
        ]


def test_rows_without_per_terrain_figures_read_as_the_jobs_one_terrain(
    client: TestClient, store: Store
) -> None:
    job = {**JOB, "scenario": {"t_max": 5.0, "step_time": 2.0, "step_height": -0.5}}
    job_id = client.post("/v1/jobs", json=job).json()["id"]
    JobWorker(store, SERVICE, workers="local").run(until_idle=True)
    with store.engine.begin() as connection:  # as rows written before terrain sets
        connection.execute(update(GenomeRow).values(terrains=None))
    for found in client.get("/v1/genomes").json()["data"]:
        assert _figures(found["terrains"]) == [
            (-0.5, found["success_rate"], found["mean_recovery"])
        ]
    best = client.get(f"/v1/jobs/{job_id}/best").json()
    assert _figures(best["terrains"]) == [(-0.5, best["success_rate"], best["mean_recovery"])]


def _refused(client: TestClient, scenario: dict[str, Any], **fields: Any) -> list[dict[str, Any]]:
    response = client.post("/v1/jobs", json={**JOB, "scenario": scenario, **fields})
    assert response.status_code == 422, response.text
    detail: list[dict[str, Any]] = response.json()["detail"]
    return detail


@pytest.mark.parametrize("step_height", [0.0, -1.0])
def test_step_height_and_step_heights_are_exclusive(client: TestClient, step_height: float) -> None:
    (error,) = _refused(client, {**SCENARIO, "step_height": step_height})
    assert error["loc"][:2] == ["body", "scenario"]
    assert "step_height" in error["msg"] and "step_heights" in error["msg"]


@pytest.mark.parametrize(
    ("heights", "loc", "words"),
    [
        ([], ["body", "scenario", "step_heights"], "at least 1"),
        ([0.0] * 17, ["body", "scenario", "step_heights"], "at most 16"),
        ([0.0, 100.5], ["body", "scenario", "step_heights", 1], "less than or equal to 100"),
        ([-100.5], ["body", "scenario", "step_heights", 0], "greater than or equal to -100"),
        (["-1"], ["body", "scenario", "step_heights", 0], "valid number"),
    ],
)
def test_a_terrain_set_is_bounded(
    client: TestClient, heights: list[Any], loc: list[Any], words: str
) -> None:
    detail = _refused(client, {**SCENARIO, "step_heights": heights})
    assert any(e["loc"] == loc and words in e["msg"] for e in detail), detail


def test_the_aggregate_is_mean_or_min(client: TestClient) -> None:
    (error,) = _refused(client, SCENARIO, aggregate="max")
    assert error["loc"] == ["body", "aggregate"] and "'mean' or 'min'" in error["msg"]


def test_an_analysis_runs_on_one_terrain(client: TestClient) -> None:
    body = {"kind": "stability_map", "mode": "online", "non_adapting": True,
            "scenario": {"step_heights": [0.0, -0.5]}}  # fmt: skip
    response = client.post("/v1/analyses", json=body)
    assert response.status_code == 422, response.text
    assert "one terrain" in response.text
