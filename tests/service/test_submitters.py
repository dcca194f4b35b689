"""Who submitted what, the read side: a job's, an analysis's and a study's record says which
token submitted it (``submitted_by``; null before tokens, or on an open service), and the lists
of jobs, analyses and studies filter by it, exactly — a held list read (ETag, long-poll) too.
The OpenAPI schema states the field and the filter. On SQLite and PostgreSQL.

Most tests here give the submitters with a plain SQL UPDATE of ``jobs.submitted_by`` and
``studies.submitted_by`` through the store's engine (:func:`submitted`), on an open service: what
is read back must be what the columns hold, whoever wrote them, and each test then controls
exactly who submitted what. The last one goes end to end through the tokens: what a token
submits is named after it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient
from pydantic import SecretStr
from sqlalchemy import update
from subprocesses import upgraded

from service import db
from service.app import create_app
from service.choices import TOKEN_NAME_PATTERN, Role
from service.models import JobRow, StudyRow
from service.schemas.analyses import AnalysisPublic
from service.schemas.jobs import JobPublic
from service.schemas.studies import StudyPublic
from service.settings import ServiceSettings
from service.store import Store

GRID = {
    "angles": {"min": 60, "max": 80, "count": 3},
    "stiffness": {"min": 10_000, "max": 40_000, "count": 3},
}
JOB = {"mode": "online", "criterion": "success_rate", "generations": 2, "population": 4,
       "grid": GRID, "scenario": {"t_max": 2}}  # fmt: skip
ANALYSIS = {"kind": "stability_map", "genome": [0, 1, 0, 0.9, 0.4, 0, 1, 1, 0.04, 0.7],
            "mode": "online", "grid": GRID, "scenario": {"t_max": 2}}  # fmt: skip
#: The lists that filter by submitter.
LISTS = ("/v1/jobs", "/v1/analyses", "/v1/studies")


@pytest.fixture
def client(database_url: str) -> Iterator[TestClient]:
    settings = ServiceSettings(database_url=upgraded(database_url))
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def post(client: TestClient, path: str, body: dict[str, Any]) -> dict[str, Any]:
    response = client.post(path, json=body)
    assert response.status_code == 201, response.text
    found: dict[str, Any] = response.json()
    return found


def study(client: TestClient, name: str, replicates: int = 2) -> dict[str, Any]:
    return post(client, "/v1/studies", {"name": name, "base": JOB, "replicates": replicates})


def submitted(client: TestClient, name: str, *ids: str, studies: tuple[str, ...] = ()) -> None:
    """Record ``name`` as the submitter of the jobs (and analyses) ``ids`` and of the studies
    ``studies`` and their jobs, with a plain SQL UPDATE through the store's engine (before any
    read of their records: a record is rendered once per version, and this changes none)."""
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    with db.writer(store.engine).begin() as connection:
        connection.execute(update(JobRow).where(JobRow.id.in_(ids)).values(submitted_by=name))
        for table, column in ((StudyRow, StudyRow.id), (JobRow, JobRow.study_id)):
            connection.execute(update(table).where(column.in_(studies)).values(submitted_by=name))


def listed(client: TestClient, path: str, **params: Any) -> tuple[list[str], int]:
    """The ids a list answers with its filters ``params``, newest first, and its count."""
    response = client.get(path, params=params)
    assert response.status_code == 200, response.text
    page = response.json()
    return [item["id"] for item in page["data"]], page["count"]


def test_records_and_answers_say_who_submitted_them(client: TestClient) -> None:
    ada, nobody = post(client, "/v1/jobs", JOB), post(client, "/v1/jobs", JOB)
    analysis = post(client, "/v1/analyses", ANALYSIS)
    made = study(client, "cy's study")
    job_ids = [job["job_id"] for job in made["jobs"]]
    submitted(client, "ada", ada["id"], analysis["id"])
    submitted(client, "cy", studies=(made["id"],))

    store: Store = client.app.state.store  # type: ignore[attr-defined]
    assert store.get_job(ada["id"]).submitted_by == "ada"
    assert store.get_job(nobody["id"]).submitted_by is None
    assert store.get_job(analysis["id"]).submitted_by == "ada"
    record = store.get_study(made["id"])
    assert record.submitted_by == "cy" and {j.submitted_by for j in record.jobs} == {"cy"}
    jobs, _ = store.list_jobs()
    assert {j.id: j.submitted_by for j in jobs} == {
        ada["id"]: "ada", nobody["id"]: None, analysis["id"]: "ada",
        **dict.fromkeys(job_ids, "cy"),
    }  # fmt: skip
    studies, _ = store.list_studies()
    assert [s.submitted_by for s in studies] == ["cy"]

    assert client.get(f"/v1/jobs/{ada['id']}").json()["submitted_by"] == "ada"
    answer = client.get(f"/v1/jobs/{nobody['id']}").json()
    assert "submitted_by" in answer and answer["submitted_by"] is None  # null, not left out
    assert JobPublic.model_validate(answer).submitted_by is None
    page = client.get("/v1/jobs").json()["data"]
    assert {j["id"]: j["submitted_by"] for j in page} == {
        ada["id"]: "ada", nobody["id"]: None, **dict.fromkeys(job_ids, "cy")
    }  # fmt: skip
    one = client.get(f"/v1/analyses/{analysis['id']}").json()
    assert AnalysisPublic.model_validate(one).submitted_by == "ada"
    assert [a["submitted_by"] for a in client.get("/v1/analyses").json()["data"]] == ["ada"]
    read = StudyPublic.model_validate(client.get(f"/v1/studies/{made['id']}").json())
    assert read.submitted_by == "cy"
    assert [s["submitted_by"] for s in client.get("/v1/studies").json()["data"]] == ["cy"]
    of_study = client.get("/v1/jobs", params={"study": made["id"]}).json()["data"]
    assert [j["submitted_by"] for j in of_study] == ["cy", "cy"]  # a study's jobs carry its


def test_the_lists_filter_by_submitter_exactly(client: TestClient) -> None:
    first, bobs, second, nobodys = (post(client, "/v1/jobs", JOB)["id"] for _ in range(4))
    adas_analysis, bobs_analysis = (post(client, "/v1/analyses", ANALYSIS)["id"] for _ in "ab")
    cys, dees = study(client, "one"), study(client, "two", replicates=1)
    submitted(client, "ada", first, second, adas_analysis)
    submitted(client, "bob", bobs, bobs_analysis)
    submitted(client, "cy", studies=(cys["id"],))
    submitted(client, "dee", studies=(dees["id"],))

    assert listed(client, "/v1/jobs", submitted_by="ada") == ([second, first], 2)  # no analysis
    assert listed(client, "/v1/jobs", submitted_by="bob") == ([bobs], 1)
    cys_jobs = [j["job_id"] for j in reversed(cys["jobs"])]
    assert listed(client, "/v1/jobs", submitted_by="cy") == (cys_jobs, 2)
    for other in ("Ada", "ad", "nobody"):  # exact: no case folding, no "contains"
        assert listed(client, "/v1/jobs", submitted_by=other) == ([], 0), other
    assert listed(client, "/v1/jobs")[1] == 7  # every evolution job without the filter
    assert nobodys in listed(client, "/v1/jobs")[0]
    client.post(f"/v1/jobs/{first}/cancel")
    assert listed(client, "/v1/jobs", submitted_by="ada", status="cancelled") == ([first], 1)
    assert listed(client, "/v1/jobs", submitted_by="ada", limit=1, offset=1) == ([first], 2)

    assert listed(client, "/v1/analyses", submitted_by="ada") == ([adas_analysis], 1)
    assert listed(client, "/v1/analyses", submitted_by="bob") == ([bobs_analysis], 1)
    assert listed(client, "/v1/analyses", submitted_by="cy") == ([], 0)

    assert listed(client, "/v1/studies", submitted_by="cy") == ([cys["id"]], 1)
    assert listed(client, "/v1/studies", submitted_by="dee") == ([dees["id"]], 1)
    assert listed(client, "/v1/studies", submitted_by="ada") == ([], 0)
    client.post(f"/v1/studies/{dees['id']}/cancel")  # a state derived from its jobs' too
    assert listed(client, "/v1/studies", submitted_by="dee", status="cancelled") == (
        [dees["id"]],
        1,
    )
    assert listed(client, "/v1/studies", submitted_by="cy", status="cancelled") == ([], 0)

    for path in LISTS:
        for bad in ("", "x" * 101, "a\x00b", "ada ", "%", "-ada"):  # never a token's name
            response = client.get(path, params={"submitted_by": bad})
            assert response.status_code == 422, (path, bad)
            assert response.json()["detail"][0]["loc"] == ["query", "submitted_by"]


def test_a_held_list_read_follows_its_filter(client: TestClient) -> None:
    """``?submitted_by=ada&wait=`` with the page's ETag stays 304 while only others' jobs
    change, and answers as soon as one of ada's does."""
    adas, bobs = post(client, "/v1/jobs", JOB)["id"], post(client, "/v1/jobs", JOB)["id"]
    submitted(client, "ada", adas)
    submitted(client, "bob", bobs)
    filtered = {"submitted_by": "ada"}
    etag = client.get("/v1/jobs", params=filtered).headers["etag"]
    everyone = client.get("/v1/jobs").headers["etag"]

    def cancel_soon(job_id: str) -> threading.Thread:
        thread = threading.Thread(
            target=lambda: (time.sleep(0.3), client.post(f"/v1/jobs/{job_id}/cancel"))
        )
        thread.start()
        return thread

    thread = cancel_soon(bobs)
    held = client.get("/v1/jobs", params={**filtered, "wait": 2.5}, headers={"If-None-Match": etag})
    thread.join()
    assert held.status_code == 304
    unfiltered = client.get("/v1/jobs", headers={"If-None-Match": everyone})
    assert unfiltered.status_code == 200  # bob's job did change the page of everyone's

    thread = cancel_soon(adas)
    started = time.monotonic()
    held = client.get("/v1/jobs", params={**filtered, "wait": 20}, headers={"If-None-Match": etag})
    waited = time.monotonic() - started
    thread.join()
    assert held.status_code == 200 and held.headers["etag"] != etag and waited < 10
    assert [(j["id"], j["status"]) for j in held.json()["data"]] == [(adas, "cancelled")]


def test_the_openapi_schema_states_the_field_and_the_filter(client: TestClient) -> None:
    document = client.get("/openapi.json").json()
    schemas = document["components"]["schemas"]
    for name in ("JobPublic", "AnalysisSummary", "AnalysisPublic", "StudyOverviewPublic",
                 "StudyPublic"):  # fmt: skip
        field = schemas[name]["properties"]["submitted_by"]
        assert field["anyOf"] == [{"type": "string"}, {"type": "null"}], name
        assert "token" in field["description"] and "null" in field["description"], name
        assert "submitted_by" not in schemas[name].get("required", []), name
    for path in LISTS:
        parameters = {p["name"]: p for p in document["paths"][path]["get"]["parameters"]}
        schema = parameters["submitted_by"]["schema"]["anyOf"][0]
        assert parameters["submitted_by"]["in"] == "query", path
        assert (schema["pattern"], schema["maxLength"]) == (TOKEN_NAME_PATTERN, 100), path


def test_what_a_token_submits_is_named_after_it(database_url: str) -> None:
    """End to end through the tokens (no SQL of the test's own): a submit token's job, analysis
    and study (and the study's jobs) carry its name, SLIPEVO_API_TOKEN's carry ``api-token``;
    a read token sees them and filters by them; GET /v1/me says who each token is."""
    url = upgraded(database_url)
    settings = ServiceSettings(database_url=url, api_token=SecretStr("the-shared-token"))
    with TestClient(create_app(settings)) as client:
        store: Store = client.app.state.store  # type: ignore[attr-defined]
        tokens = {name: store.create_token(name, role)[1] for name, role in
                  (("ada", Role.SUBMIT), ("bob", Role.SUBMIT), ("reader", Role.READ))}  # fmt: skip
        tokens["api-token"] = "the-shared-token"

        def as_(name: str) -> dict[str, str]:
            return {"Authorization": f"Bearer {tokens[name]}"}

        def submit(name: str, path: str, body: dict[str, Any]) -> dict[str, Any]:
            response = client.post(path, json=body, headers=as_(name))
            assert response.status_code == 201, response.text
            found: dict[str, Any] = response.json()
            assert found["submitted_by"] == name, path
            return found

        adas = submit("ada", "/v1/jobs", JOB)["id"]
        adas_analysis = submit("ada", "/v1/analyses", ANALYSIS)["id"]
        adas_study = submit("ada", "/v1/studies", {"name": "s", "base": JOB, "replicates": 2})
        bobs = submit("bob", "/v1/jobs", JOB)["id"]
        shared = submit("api-token", "/v1/jobs", JOB)["id"]

        reader = as_("reader")
        assert client.get(f"/v1/jobs/{adas}", headers=reader).json()["submitted_by"] == "ada"
        answer = client.get(f"/v1/analyses/{adas_analysis}", headers=reader).json()
        assert answer["submitted_by"] == "ada"
        study = client.get(f"/v1/studies/{adas_study['id']}", headers=reader).json()
        assert study["submitted_by"] == "ada"
        study_jobs = [j["job_id"] for j in reversed(adas_study["jobs"])]

        def ids(path: str, name: str) -> list[str]:
            page = client.get(path, params={"submitted_by": name}, headers=reader).json()
            return [item["id"] for item in page["data"]]

        assert ids("/v1/jobs", "ada") == [*study_jobs, adas]  # newest first
        assert ids("/v1/jobs", "bob") == [bobs]
        assert ids("/v1/jobs", "api-token") == [shared]
        assert ids("/v1/jobs", "reader") == []
        assert ids("/v1/analyses", "ada") == [adas_analysis]
        assert ids("/v1/studies", "ada") == [adas_study["id"]]
        assert ids("/v1/studies", "bob") == []
        for name, role in (("ada", "submit"), ("reader", "read"), ("api-token", "admin")):
            me = client.get("/v1/me", headers=as_(name)).json()
            assert (me["name"], me["role"]) == (name, role)
