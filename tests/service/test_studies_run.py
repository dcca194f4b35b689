"""A study's jobs are run by a real job worker, as any jobs: the study succeeds, its progress,
times and ETA follow its jobs, and each job's best is the one its variant's settings evolve to
when run alone (here, without the service). On SQLite and PostgreSQL."""

from __future__ import annotations

from datetime import datetime

import pytest
from fastapi.testclient import TestClient
from small import TINY_GRID
from subprocesses import upgraded

from service.app import create_app
from service.jobworker import JobWorker
from service.schemas.jobs import JobCreate
from service.settings import ServiceSettings
from service.store import Store
from worker.ga import evolve
from worker.run import best_record, evaluator_for
from worker.settings import EvolutionSettings, to_json_dict

BASE = {
    "mode": "online",
    "criterion": "success_rate",
    "generations": 2,
    "population": 4,
    "seed": 3,
    "grid": to_json_dict(TINY_GRID),
    "scenario": {"t_max": 3},
}


def test_a_studys_jobs_run_to_success_with_the_results_they_get_alone(database_url: str) -> None:
    settings = ServiceSettings(database_url=upgraded(database_url))
    body = {"name": "run", "base": BASE, "vary": {"body.mass": [70, 90]}, "replicates": 2}
    with TestClient(create_app(settings)) as client:
        made = client.post("/v1/studies", json=body).json()
        path = f"/v1/studies/{made['id']}"
        store: Store = client.app.state.store  # type: ignore[attr-defined]
        worker = JobWorker(store, ServiceSettings(), workers="local")
        claim = store.claim_next_job("first", lease_seconds=60)  # one job, one generation
        assert claim is not None and claim.job.variant_index == 0
        store.release(claim)
        worker.run(until_idle=True)
        study = client.get(path).json()
        jobs = [client.get(f"/v1/jobs/{j['job_id']}").json() for j in study["jobs"]]
        best = [client.get(f"/v1/jobs/{j['job_id']}/best").json() for j in study["jobs"]]

    assert study["status"] == "succeeded", study
    assert study["counts"]["succeeded"] == 4 and sum(study["counts"].values()) == 4
    assert study["progress"] == {"generation": 8, "total": 8}
    assert study["eta_seconds"] == 0.0
    starts = [datetime.fromisoformat(j["started_at"]) for j in jobs]
    ends = [datetime.fromisoformat(j["finished_at"]) for j in jobs]
    assert datetime.fromisoformat(study["started_at"]) == min(starts)
    assert datetime.fromisoformat(study["finished_at"]) == max(ends)
    assert [j["variant"] for j in study["jobs"]] == [
        {"body.mass": 70, "seed": 3},
        {"body.mass": 70, "seed": 4},
        {"body.mass": 90, "seed": 3},
        {"body.mass": 90, "seed": 4},
    ]
    genomes = []
    for entry, job, got in zip(study["jobs"], jobs, best, strict=True):
        assert entry["status"] == job["status"] == "succeeded"
        assert entry["progress"] == job["progress"] == {"generation": 2, "total": 2}
        assert entry["best"] == job["best"]
        mass, seed = entry["variant"]["body.mass"], entry["variant"]["seed"]
        alone = JobCreate.model_validate({**BASE, "body": {"mass": mass}, "seed": seed})
        alone = alone.to_settings()  # the job request one would submit on its own
        assert EvolutionSettings.from_dict(job["settings"]) == alone
        with evaluator_for(alone, "local") as evaluator:
            expected = best_record(alone, evolve(alone, evaluator)).model_dump(mode="json")
        assert {k: v for k, v in got.items() if k not in ("job_id", "status")} == expected
        genomes.append(tuple(expected["genome"]))
    assert len(set(genomes)) > 1  # the variants differ (seeds and masses do matter)


def test_eta_is_the_generations_left_at_the_pace_so_far(database_url: str) -> None:
    """Two of four one-generation jobs done: the ETA is the time those took (from the first
    start to the latest change of a job) per generation, for the two generations left."""
    settings = ServiceSettings(database_url=upgraded(database_url))
    body = {"name": "eta", "base": {**BASE, "generations": 1}, "replicates": 4}
    with TestClient(create_app(settings)) as client:
        made = client.post("/v1/studies", json=body).json()
        store: Store = client.app.state.store  # type: ignore[attr-defined]
        worker = JobWorker(store, ServiceSettings(), workers="local")
        for _ in range(2):
            claim = store.claim_next_job("w", lease_seconds=60)
            assert claim is not None
            assert worker.run_job(claim) == "succeeded"
        study = client.get(f"/v1/studies/{made['id']}").json()
        jobs = [client.get(f"/v1/jobs/{j['job_id']}").json() for j in study["jobs"]]
        (listed,) = client.get("/v1/studies", params={"status": "running"}).json()["data"]
    assert listed == {k: v for k, v in study.items() if k != "jobs"}
    assert [j["status"] for j in jobs] == ["succeeded", "succeeded", "queued", "queued"]
    assert study["status"] == "running" and study["progress"] == {"generation": 2, "total": 4}
    started = min(datetime.fromisoformat(j["started_at"]) for j in jobs[:2])
    latest = max(datetime.fromisoformat(j["updated_at"]) for j in jobs)
    assert latest > started
    assert study["eta_seconds"] == pytest.approx((latest - started).total_seconds() / 2 * 2)
    assert study["finished_at"] is None
