"""A study whose ``vary`` is a list of objects: the union of their factorials, in order, each a
job with its own object's paths; its refusals (a duplicate request, a bad value located in it)."""

from __future__ import annotations

import copy
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient
from subprocesses import upgraded

from service.app import create_app
from service.schemas.studies import StudyCreate
from service.settings import ServiceSettings
from service.studies import JobLimit, Limits, expand

BASE: dict[str, Any] = {
    "mode": "offline",
    "criterion": "success_rate",
    "generations": 2,
    "population": 4,
    "seed": 5,
    "grid": {
        "angles": {"min": 60, "max": 80, "count": 3},
        "stiffness": {"min": 10_000, "max": 40_000, "count": 3},
    },
    "scenario": {"t_max": 2, "step_time": 1},
}
ROOMY = Limits(max_variants=1000, job=JobLimit(1e14), max_study_lane_steps=1e16)
#: The shape of the paper's protocol: mode × criterion × seed, then a terrain set's runs.
UNION = [
    {"mode": ["offline", "online"], "criterion": ["success_rate", "recovery_time"], "seed": [1, 2]},
    {"mode": ["online"], "scenario.step_heights": [[0.0, -0.5]], "seed": [1, 2]},
]


def study(**fields: Any) -> dict[str, Any]:
    return {"name": "u", "base": copy.deepcopy(BASE), **fields}


@pytest.fixture
def client(database_url: str) -> Iterator[TestClient]:
    settings = ServiceSettings(database_url=upgraded(database_url))
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def test_the_union_is_each_factorial_in_turn_with_its_own_paths() -> None:
    variants = expand(StudyCreate.model_validate(study(vary=UNION)), ROOMY)
    by_hand = [
        {"mode": m, "criterion": c, "seed": s}
        for m in ("offline", "online")
        for c in ("success_rate", "recovery_time")
        for s in (1, 2)
    ] + [{"mode": "online", "scenario.step_heights": [0.0, -0.5], "seed": s} for s in (1, 2)]
    assert [v.values for v in variants] == by_hand
    assert [v.index for v in variants] == list(range(10))
    rough = variants[8].settings
    assert (rough.mode, rough.criterion, rough.seed) == ("online", "success_rate", 1)
    assert rough.scenario.step_heights == (0.0, -0.5) and rough.scenario.t_max == 2


def test_replicates_are_the_last_axis_of_each_factorial() -> None:
    vary = [{"mode": ["offline"]}, {"mode": ["online"], "criterion": ["recovery_time"]}]
    variants = expand(StudyCreate.model_validate(study(vary=vary, replicates=2)), ROOMY)
    assert [v.values for v in variants] == [
        {"mode": "offline", "seed": 5},
        {"mode": "offline", "seed": 6},
        {"mode": "online", "criterion": "recovery_time", "seed": 5},
        {"mode": "online", "criterion": "recovery_time", "seed": 6},
    ]


def test_a_union_study_runs_as_its_jobs(client: TestClient) -> None:
    response = client.post("/v1/studies", json=study(vary=UNION))
    assert response.status_code == 201, response.text
    created = response.json()
    assert created["variants"] == 10 and created["request"]["vary"] == UNION
    jobs = created["jobs"]
    assert jobs[9]["variant"] == {"mode": "online", "scenario.step_heights": [0.0, -0.5], "seed": 2}
    job = client.get(f"/v1/jobs/{jobs[9]['job_id']}").json()
    assert job["settings"]["scenario"]["step_heights"] == [0.0, -0.5]
    assert job["study_id"] == created["id"] and job["variant"] == jobs[9]["variant"]


def test_a_request_twice_in_the_union_is_refused(client: TestClient) -> None:
    vary = [{"seed": [1, 2]}, {"seed": [3, 2]}]
    response = client.post("/v1/studies", json=study(vary=vary))
    assert response.status_code == 422, response.text
    (error,) = response.json()["detail"]
    assert error["loc"] == ["body", "vary", 3]
    assert "variant 3 (seed=2)" in error["msg"] and "variant 1" in error["msg"]
    assert client.get("/v1/studies").json()["count"] == 0


@pytest.mark.parametrize(
    ("vary", "loc"),
    [
        ([{"seed": [1]}, {"body.mass": ["heavy"]}], ["body", "vary", 1, "body", "mass"]),
        ([], ["body", "vary"]),
        ([{"seed": []}], ["body", "vary", 0, "seed"]),
        ([{"bogus.path": [1]}], ["body", "vary", "bogus.path"]),
    ],
)
def test_a_bad_union_is_refused_where_it_is_bad(
    client: TestClient, vary: list[Any], loc: list[Any]
) -> None:
    response = client.post("/v1/studies", json=study(vary=vary))
    assert response.status_code == 422, response.text
    assert response.json()["detail"][0]["loc"] == loc


def test_replicate_over_must_vary_in_every_object(client: TestClient) -> None:
    vary = [{"body.mass": [70, 80]}, {"criterion": ["recovery_time"]}]
    response = client.post("/v1/studies", json=study(vary=vary, replicate_over="body.mass"))
    assert response.status_code == 422
    assert "in each of its objects" in response.json()["detail"][0]["msg"]


def test_a_non_finite_value_is_located_in_its_object(client: TestClient) -> None:
    text = '{"name": "u", "base": {"mode": "online", "criterion": "success_rate", '
    text += '"generations": 1}, "vary": [{"seed": [1]}, {"body.mass": [NaN]}]}'
    response = client.post(
        "/v1/studies", content=text, headers={"content-type": "application/json"}
    )
    assert response.status_code == 422
    assert response.json()["detail"][0]["loc"][:4] == ["body", "vary", 1, "body.mass"]
