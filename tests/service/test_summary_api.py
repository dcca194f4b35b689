"""``GET /v1/studies/{id}/summary`` and ``/plots/{curves|boxes}`` end to end: a small study
(2 masses × 3 seeds) run by a real job worker, its summary checked against an independent
computation from the jobs' own ``/best`` answers; a study still running is summarised over its
finished runs."""

from __future__ import annotations

import csv
import io
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from matplotlib.image import imread
from percentile_bootstrap import scipy_interval
from scipy import stats
from service_helpers import run_queue
from subprocesses import upgraded

from service.app import create_app
from service.records import JobStatus
from service.settings import ServiceSettings
from service.store import Store
from service.summaries import BOOTSTRAP, CSV_COLUMNS

#: A quick offline base job: 3 × 3 starts, 4 genomes, 2 generations.
BASE: dict[str, Any] = {
    "mode": "offline",
    "criterion": "success_rate",
    "generations": 2,
    "population": 4,
    "seed": 11,
    "grid": {
        "angles": {"min": 60, "max": 80, "count": 3},
        "stiffness": {"min": 10_000, "max": 40_000, "count": 3},
    },
    "scenario": {"t_max": 5},
    "rules": {"max_episodes": 10},
}
MASSES = [70.0, 90.0]


def study_request(replicates: int) -> dict[str, Any]:
    return {"name": "mass", "base": BASE, "vary": {"body.mass": MASSES},
            "replicates": replicates}  # fmt: skip


@pytest.fixture
def client(database_url: str) -> Iterator[TestClient]:
    settings = ServiceSettings(database_url=upgraded(database_url))
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def create(client: TestClient, replicates: int) -> dict[str, Any]:
    response = client.post("/v1/studies", json=study_request(replicates))
    assert response.status_code == 201, response.text
    study: dict[str, Any] = response.json()
    return study


def summary(client: TestClient, study_id: str, **params: Any) -> dict[str, Any]:
    response = client.get(f"/v1/studies/{study_id}/summary", params=params)
    assert response.status_code == 200, response.text
    found: dict[str, Any] = response.json()
    return found


def bests(client: TestClient, study: dict[str, Any], mass: float) -> list[dict[str, Any]]:
    """The ``/best`` answers of the study's jobs of ``mass`` that succeeded, in index order."""
    jobs = client.get(f"/v1/studies/{study['id']}").json()["jobs"]
    found = []
    for job in sorted(jobs, key=lambda j: j["index"]):
        if job["variant"]["body.mass"] == mass and job["status"] == JobStatus.SUCCEEDED:
            best = client.get(f"/v1/jobs/{job['job_id']}/best").json()
            found.append(best | {"seed": job["variant"]["seed"], "index": job["index"]})
    return found


def check_group(group: dict[str, Any], answers: list[dict[str, Any]]) -> None:
    """A group's runs and statistics against the jobs' /best answers, computed here."""
    assert group["n"] == len(answers)
    assert [r["job_id"] for r in group["runs"]] == [a["job_id"] for a in answers]
    assert [r["replicate"] for r in group["runs"]] == [a["seed"] for a in answers]
    for run, answer in zip(group["runs"], answers, strict=True):
        assert run["genome"] == answer["genome"]
        assert (run["success_rate"], run["mean_recovery"], run["generation"]) == (
            answer["success_rate"], answer["mean_recovery"], answer["generation"])  # fmt: skip
    for name in ("success_rate", "mean_recovery"):
        values = np.array([a[name] for a in answers])
        described = group[name]
        assert described["mean"] == pytest.approx(values.mean(), rel=1e-12, abs=1e-12)
        if len(values) > 1:
            assert described["sd"] == pytest.approx(values.std(ddof=1), rel=1e-12, abs=1e-12)
        else:
            assert described["sd"] is None
        assert described["median"] == pytest.approx(np.median(values), rel=1e-12)
        assert (described["min"], described["max"]) == (values.min(), values.max())
    # the best under success_rate: highest success rate, then lowest recovery, then first
    ranked = sorted(answers, key=lambda a: (-a["success_rate"], a["mean_recovery"], a["index"]))
    assert group["best"]["job_id"] == ranked[0]["job_id"]


def check_comparison(compared: dict[str, Any], values: np.ndarray, reference: np.ndarray) -> None:
    assert (compared["n"], compared["n_reference"]) == (len(values), len(reference))
    assert compared["difference"] == pytest.approx(values.mean() - reference.mean(), abs=1e-12)
    expected = stats.mannwhitneyu(values, reference, alternative="two-sided").pvalue
    assert compared["p_value"] == pytest.approx(float(expected), rel=1e-12)
    low, high = scipy_interval(values, reference, resamples=BOOTSTRAP.resamples,
                               seed=BOOTSTRAP.seed, confidence=BOOTSTRAP.confidence)  # fmt: skip
    assert (compared["ci_low"], compared["ci_high"]) == pytest.approx((low, high), abs=1e-9)
    assert compared["ci_low"] <= compared["difference"] <= compared["ci_high"]


def test_a_finished_study_is_summarised_from_its_jobs_bests(client: TestClient) -> None:
    study = create(client, replicates=3)
    run_queue(client)
    found = summary(client, study["id"])
    assert found["study_id"] == study["id"]
    assert (found["complete"], found["note"]) == (True, None)
    assert (found["runs_finished"], found["runs_total"], found["reference"]) == (6, 6, 0)
    assert found["replicate_over"] == "seed" and found["recovery_unit"] == "episodes"
    assert found["bootstrap"] == BOOTSTRAP.model_dump()
    assert [g["values"] for g in found["groups"]] == [{"body.mass": m} for m in MASSES]
    answers = [bests(client, study, mass) for mass in MASSES]
    for group, group_answers in zip(found["groups"], answers, strict=True):
        assert group["runs_total"] == 3
        check_group(group, group_answers)
    assert found["groups"][0]["versus_reference"] is None
    versus = found["groups"][1]["versus_reference"]
    for name in ("success_rate", "mean_recovery"):
        values, reference = (np.array([a[name] for a in group]) for group in answers[::-1])
        check_comparison(versus[name], values, reference)
    everyone = [a for group in answers for a in group]
    ranked = sorted(everyone, key=lambda a: (-a["success_rate"], a["mean_recovery"], a["index"]))
    assert found["best"]["job_id"] == ranked[0]["job_id"]

    # the other group as the reference; an unknown one is a 422 naming the query field
    other = summary(client, study["id"], reference=1)
    assert other["groups"][1]["versus_reference"] is None
    assert other["groups"][0]["versus_reference"]["success_rate"]["difference"] == pytest.approx(
        -versus["success_rate"]["difference"], abs=1e-12)  # fmt: skip
    for bad in ("2", "-1", "first"):
        refused = client.get(f"/v1/studies/{study['id']}/summary", params={"reference": bad})
        assert refused.status_code == 422, refused.text
        assert refused.json()["detail"][0]["loc"] == ["query", "reference"]
    assert "2 groups" in client.get(f"/v1/studies/{study['id']}/summary?reference=2").text
    assert client.get(f"/v1/studies/{'0' * 32}/summary").status_code == 404

    check_csv(client, study["id"], found)
    check_plots(client, study["id"])


def check_csv(client: TestClient, study_id: str, found: dict[str, Any]) -> None:
    response = client.get(f"/v1/studies/{study_id}/summary", params={"format": "csv"})
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(response.text)))
    assert tuple(csv.reader(io.StringIO(response.text)).__next__()) == CSV_COLUMNS
    assert [int(row["group"]) for row in rows] == [0, 1]
    for row, group in zip(rows, found["groups"], strict=True):
        assert int(row["n"]) == group["n"]
        assert float(row["success_rate_mean"]) == group["success_rate"]["mean"]
        assert float(row["mean_recovery_median"]) == group["mean_recovery"]["median"]
        assert row["best_job_id"] == group["best"]["job_id"]
    versus = found["groups"][1]["versus_reference"]["success_rate"]
    assert float(rows[1]["success_rate_p_value"]) == versus["p_value"]
    assert float(rows[1]["success_rate_ci_low"]) == versus["ci_low"]
    assert rows[0]["success_rate_p_value"] == ""


def check_plots(client: TestClient, study_id: str) -> None:
    for name in ("curves", "boxes"):
        png = client.get(f"/v1/studies/{study_id}/plots/{name}")
        assert png.status_code == 200 and png.headers["content-type"] == "image/png"
        assert png.content.startswith(b"\x89PNG\r\n\x1a\n")
        assert imread(io.BytesIO(png.content), format="png").shape[:2] == (600, 900)
        again = client.get(f"/v1/studies/{study_id}/plots/{name}",
                           headers={"If-None-Match": png.headers["etag"]})  # fmt: skip
        assert again.status_code == 304
        svg = client.get(f"/v1/studies/{study_id}/plots/{name}", params={"format": "svg"})
        assert svg.status_code == 200 and svg.headers["content-type"] == "image/svg+xml"
        assert ET.fromstring(svg.content).tag == "{http://www.w3.org/2000/svg}svg"
        assert b"mean recovery (episodes)" in svg.content
        for mass in MASSES:  # every group drawn (SVG keeps each text as a comment)
            label = f"body.mass={mass}" + (" (median of 3)" if name == "curves" else "")
            assert label.encode() in svg.content
    assert client.get(f"/v1/studies/{study_id}/plots/violin").status_code == 422
    assert client.get(f"/v1/studies/{study_id}/plots/curves?format=jpeg").status_code == 422


def test_a_running_study_is_summarised_over_its_finished_runs(client: TestClient) -> None:
    study = create(client, replicates=2)
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    held = store.claim_next_job("held-worker", lease_seconds=600)  # the study's first job
    assert held is not None and held.job.id == study["jobs"][0]["job_id"]
    run_queue(client)
    first = client.get(f"/v1/studies/{study['id']}/summary")
    partial = first.json()
    assert (partial["complete"], partial["runs_finished"], partial["runs_total"]) == (False, 3, 4)
    assert partial["note"] == "summarised over its finished runs: 3 of 4; 1 not finished yet"
    assert [(g["n"], g["runs_total"]) for g in partial["groups"]] == [(1, 2), (2, 2)]
    check_group(partial["groups"][0], bests(client, study, MASSES[0]))
    versus = partial["groups"][1]["versus_reference"]["success_rate"]
    assert (versus["n"], versus["n_reference"]) == (2, 1)
    assert client.get(f"/v1/studies/{study['id']}/plots/curves").status_code == 200

    store.release(held)
    run_queue(client)
    complete = client.get(f"/v1/studies/{study['id']}/summary",
                          headers={"If-None-Match": first.headers["etag"]})  # fmt: skip
    assert complete.status_code == 200 and complete.headers["etag"] != first.headers["etag"]
    done = complete.json()
    assert (done["complete"], done["runs_finished"], done["note"]) == (True, 4, None)
    check_group(done["groups"][0], bests(client, study, MASSES[0]))
    unchanged = client.get(f"/v1/studies/{study['id']}/summary",
                           headers={"If-None-Match": complete.headers["etag"]})  # fmt: skip
    assert unchanged.status_code == 304
