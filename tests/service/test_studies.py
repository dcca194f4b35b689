"""Studies through the API: the factorial's order and counts, every refusal (422), idempotency,
creation in one transaction, reading (ETag, 304, long-poll), listing, cancelling, and a study's
jobs as jobs. On SQLite and PostgreSQL where a database is involved."""

from __future__ import annotations

import copy
import dataclasses
import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select
from subprocesses import upgraded

from service.app import create_app
from service.models import EvolutionRow, JobRow, StudyRow
from service.records import JobStatus
from service.schemas.studies import StudyCreate
from service.settings import ServiceSettings
from service.store import Store, StudyJob
from service.studies import JobLimit, Limits, StudyRefusedError, expand
from worker.budget import evolution_budget
from worker.settings import EvolutionSettings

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
    "scenario": {"t_max": 2},
}
#: Limits no test study reaches unless it means to.
ROOMY = Limits(max_variants=1000, job=JobLimit(1e14), max_study_lane_steps=1e16)


def study(**fields: Any) -> dict[str, Any]:
    """A study request on :data:`BASE` with ``fields``."""
    return {"name": "s", "base": copy.deepcopy(BASE), **fields}


def client_on(url: str, **settings: Any) -> TestClient:
    return TestClient(create_app(ServiceSettings(database_url=url, **settings)))


@pytest.fixture
def url(database_url: str) -> str:
    return upgraded(database_url)


@pytest.fixture
def client(url: str) -> Iterator[TestClient]:
    with client_on(url) as test_client:
        yield test_client


def create(client: TestClient, body: dict[str, Any], **headers: str) -> dict[str, Any]:
    response = client.post("/v1/studies", json=body, headers=headers)
    assert response.status_code == 201, response.text
    found: dict[str, Any] = response.json()
    return found


def refused(client: TestClient, body: dict[str, Any]) -> list[dict[str, Any]]:
    response = client.post("/v1/studies", json=body)
    assert response.status_code == 422, response.text
    detail: list[dict[str, Any]] = response.json()["detail"]
    return detail


def rows(store: Store) -> tuple[int, int, int]:
    """Studies, jobs and evolution rows in the database."""
    with store.engine.connect() as connection:
        return tuple(  # type: ignore[return-value]
            connection.scalar(select(func.count()).select_from(table)) or 0
            for table in (StudyRow, JobRow, EvolutionRow)
        )


# --- expansion (no database) ---------------------------------------------------------------


def test_the_factorial_is_in_key_order_first_slowest_replicates_fastest() -> None:
    masses, heights = [70.0, 80.0, 90.0], [[0.0], [0.0, 0.02, -0.02]]
    request = StudyCreate.model_validate(
        study(vary={"body.mass": masses, "scenario.step_heights": heights}, replicates=2)
    )
    variants = expand(request, ROOMY)
    expected = []  # nested loops, the first key outermost, the replicates innermost
    for mass in masses:
        for terrain in heights:
            for seed in (5, 6):  # consecutive seeds from the base's
                expected.append({"body.mass": mass, "scenario.step_heights": terrain, "seed": seed})
    assert [v.values for v in variants] == expected
    assert [v.index for v in variants] == list(range(12))
    for v in variants:
        assert v.settings.body.mass == v.values["body.mass"]
        assert v.settings.scenario.terrains == tuple(v.values["scenario.step_heights"])
        assert v.settings.seed == v.values["seed"]
        assert v.settings.grid.angles.count == 3  # the rest is the base's
        assert v.budget == evolution_budget(v.settings)


def test_replicates_start_from_the_default_seed_and_vary_alone() -> None:
    base = {k: v for k, v in BASE.items() if k != "seed"}
    request = StudyCreate.model_validate({"name": "r", "base": base, "replicates": 3})
    default = EvolutionSettings().seed
    assert [v.values for v in expand(request, ROOMY)] == [{"seed": default + r} for r in range(3)]


def test_an_unvarying_study_is_its_base_once() -> None:
    variants = expand(StudyCreate.model_validate(study()), ROOMY)
    assert len(variants) == 1 and variants[0].values == {}
    assert variants[0].settings == StudyCreate.model_validate(study()).base.to_settings()


def test_a_variant_keeps_the_bases_unset_fields_unset() -> None:
    """The base leaves step_height unset, so varying step_heights is no conflict; a base that
    gives step_height is refused for every variant that sets step_heights."""
    ok = study(vary={"scenario.step_heights": [[0.0, 0.01]]})
    assert expand(StudyCreate.model_validate(ok), ROOMY)[0].settings.scenario.terrains == (
        0.0,
        0.01,
    )
    clash = copy.deepcopy(ok)
    clash["base"]["scenario"]["step_height"] = 0.0
    with pytest.raises(StudyRefusedError) as caught:
        expand(StudyCreate.model_validate(clash), ROOMY)
    assert [r.loc[:3] for r in caught.value.refusals] == [("body", "vary", 0)]
    assert "exclusive" in caught.value.refusals[0].msg


# --- creation and refusals -------------------------------------------------------------------


def test_a_study_is_created_with_its_jobs(client: TestClient) -> None:
    criteria = ["success_rate", "recovery_time"]
    body = study(vary={"body.mass": [70, 90], "criterion": criteria})
    response = client.post("/v1/studies", json=body)
    assert response.status_code == 201, response.text
    found = response.json()
    assert response.headers["location"] == f"/v1/studies/{found['id']}"
    assert found["status"] == "queued" and found["variants"] == 4
    assert found["counts"] == dict.fromkeys(JobStatus, 0) | {"queued": 4}
    assert found["progress"] == {"generation": 0, "total": 8}
    assert found["started_at"] is None and found["finished_at"] is None
    assert found["eta_seconds"] is None
    assert found["replicate_over"] == "seed"
    assert found["request"] == {
        "name": "s",
        "base": BASE,  # as submitted: nothing filled in
        "vary": {"body.mass": [70, 90], "criterion": criteria},
        "replicates": None,
        "replicate_over": "seed",
    }
    variants = [j["variant"] for j in found["jobs"]]
    assert variants == [
        {"body.mass": 70, "criterion": "success_rate"},
        {"body.mass": 70, "criterion": "recovery_time"},
        {"body.mass": 90, "criterion": "success_rate"},
        {"body.mass": 90, "criterion": "recovery_time"},
    ]
    assert [j["index"] for j in found["jobs"]] == [0, 1, 2, 3]
    budgets = []
    for entry in found["jobs"]:
        job = client.get(f"/v1/jobs/{entry['job_id']}").json()
        assert job["study_id"] == found["id"] and job["variant"] == entry["variant"]
        assert job["name"] == f"s #{entry['index']}"
        assert job["settings"]["body"]["mass"] == entry["variant"]["body.mass"]
        assert job["criterion"] == entry["variant"]["criterion"]
        assert job["status"] == "queued" and entry["status"] == "queued"
        budgets.append(job["budget"]["lane_steps"])
    assert found["budget"] == {"lane_steps": sum(budgets), "max_job_lane_steps": max(budgets)}
    assert client.get("/v1/jobs").json()["count"] == 4  # ordinary jobs


def test_jobs_outside_a_study_say_so(client: TestClient) -> None:
    job = client.post("/v1/jobs", json=BASE).json()
    assert job["study_id"] is None and job["variant"] is None


@pytest.mark.parametrize(
    ("fields", "loc", "words"),
    [
        ({"vary": {"body.weight": [1]}}, ["body", "vary", "body.weight"], "unknown path"),
        ({"vary": {"grid": [1]}}, ["body", "vary", "grid"], "unknown path"),
        ({"vary": {"name": ["a"]}}, ["body", "vary", "name"], "cannot vary"),
        ({"vary": {"seed": [1, 2]}, "replicates": 2}, ["body", "replicates"], "not both"),
        ({"replicate_over": "body.mass"}, ["body", "replicate_over"], "does not vary"),
        (
            {"vary": {"body.mass": [70]}, "replicates": 2, "replicate_over": "body.mass"},
            ["body", "replicate_over"],
            "must be seed",
        ),
    ],
)
def test_a_malformed_study_is_refused_naming_the_field(
    client: TestClient, fields: dict[str, Any], loc: list[Any], words: str
) -> None:
    (error,) = refused(client, study(**fields))
    assert error["loc"] == loc and words in error["msg"], error


@pytest.mark.parametrize(
    "fields",
    [
        {"vary": {"body.mass": []}},
        {"vary": {"body.mass": [{"kg": 70}]}},
        {"replicates": 0},
        {"name": ""},
        {"name": "x" * 191},
        {"other": 1},
    ],
)
def test_a_study_that_breaks_its_schema_is_refused(
    client: TestClient, fields: dict[str, Any]
) -> None:
    assert refused(client, study(**fields))


def test_a_non_finite_value_is_refused(client: TestClient) -> None:
    text = '{"name": "s", "base": {"mode": "online", "criterion": "success_rate", '
    text += '"generations": 1}, "vary": {"body.mass": [NaN]}}'
    response = client.post(
        "/v1/studies", content=text, headers={"content-type": "application/json"}
    )
    assert response.status_code == 422
    assert response.json()["detail"][0]["loc"][:3] == ["body", "vary", "body.mass"]


def test_a_base_with_a_name_is_refused(client: TestClient) -> None:
    body = study()
    body["base"]["name"] = "mine"
    (error,) = refused(client, body)
    assert error["loc"] == ["body", "base", "name"]


def test_a_bad_variant_is_refused_naming_its_index_values_field_and_reason(
    client: TestClient,
) -> None:
    detail = refused(client, study(vary={"body.mass": [70, -1]}, replicates=2))
    assert [e["loc"] for e in detail] == [
        ["body", "vary", 2, "body", "mass"],
        ["body", "vary", 3, "body", "mass"],
    ]
    assert detail[0]["msg"] == (
        "variant 2 (body.mass=-1, seed=5): body.mass: Input should be greater than or equal to 0.1"
    )
    assert detail[1]["msg"].startswith("variant 3 (body.mass=-1, seed=6): body.mass: ")
    assert [e["ctx"] for e in detail] == [{"variant": 2}, {"variant": 3}]
    assert client.get("/v1/studies").json()["count"] == 0
    assert client.get("/v1/jobs").json()["count"] == 0


def test_a_refusal_names_at_most_twenty_variants(client: TestClient) -> None:
    detail = refused(client, study(vary={"population": [1], "seed": list(range(30))}))
    assert len(detail) == 20 and [e["loc"][2] for e in detail] == list(range(20))


def test_a_variant_over_the_job_budget_is_refused(url: str) -> None:
    settings = StudyCreate.model_validate(study()).base.to_settings()
    budgets = [
        evolution_budget(dataclasses.replace(settings, generations=n)).lane_steps for n in (2, 3, 4)
    ]
    limit = (budgets[1] + budgets[2]) / 2
    with client_on(url, max_lane_steps=limit) as client:
        detail = refused(client, study(vary={"generations": [2, 3, 4]}))
    assert [e["loc"] for e in detail] == [["body", "vary", 2]]
    assert detail[0]["msg"].startswith("variant 2 (generations=4): this needs up to ")
    assert "SLIPEVO_MAX_LANE_STEPS" in detail[0]["msg"]
    assert detail[0]["ctx"] == {"variant": 2, "lane_steps": budgets[2], "limit": limit}


def test_a_study_over_its_total_budget_is_refused_and_creates_nothing(url: str) -> None:
    one = evolution_budget(StudyCreate.model_validate(study()).base.to_settings()).lane_steps
    with client_on(url, max_study_lane_steps=one * 2.5) as client:
        create(client, study(replicates=2))
        (error,) = refused(client, study(replicates=3))
        assert error["loc"] == ["body"] and "SLIPEVO_MAX_STUDY_LANE_STEPS" in error["msg"]
        assert error["ctx"] == {"lane_steps": 3 * one, "limit": one * 2.5}
        assert client.get("/v1/studies").json()["count"] == 1
        assert client.get("/v1/jobs").json()["count"] == 2


def test_more_variants_than_the_limit_are_refused_before_any_is_built(url: str) -> None:
    with client_on(url, max_study_variants=6) as client:
        create(client, study(vary={"body.mass": [70, 80, 90]}, replicates=2))
        # 4 × 10**6 variants: refused from the count alone (building them would take minutes)
        body = study(vary={"body.mass": [70, 80, 90, 100]}, replicates=1_000)
        body["vary"]["seed"] = list(range(1000))
        del body["replicates"]
        body["vary"]["population"] = [4, 5, 6, 7]
        started = time.monotonic()
        (error,) = refused(client, body)
        assert time.monotonic() - started < 5
        assert error["loc"] == ["body", "vary"] and "SLIPEVO_MAX_STUDY_VARIANTS" in error["msg"]
        assert error["ctx"] == {"variants": 16_000, "limit": 6}


# --- idempotency and one transaction ---------------------------------------------------------


def test_an_idempotency_key_replays_its_study_or_refuses_another_request(
    client: TestClient,
) -> None:
    body = study(replicates=2)
    first = client.post("/v1/studies", json=body, headers={"Idempotency-Key": "k1"})
    assert first.status_code == 201 and "idempotent-replayed" not in first.headers
    again = client.post("/v1/studies", json=body, headers={"Idempotency-Key": "k1"})
    assert again.status_code == 201 and again.headers["idempotent-replayed"] == "true"
    assert again.json() == first.json()
    assert again.headers["location"] == first.headers["location"]
    other = client.post("/v1/studies", json=study(replicates=3), headers={"Idempotency-Key": "k1"})
    assert other.status_code == 422
    assert other.json()["detail"][0]["loc"] == ["header", "idempotency-key"]
    assert client.get("/v1/studies").json()["count"] == 1
    assert client.get("/v1/jobs").json()["count"] == 2
    # a study's keys are its own: the same key on a job makes a job
    assert client.post("/v1/jobs", json=BASE, headers={"Idempotency-Key": "k1"}).status_code == 201


def test_concurrent_requests_with_one_key_make_one_study(url: str) -> None:
    stores = [Store.open(url) for _ in range(4)]
    settings = StudyCreate.model_validate(study()).base.to_settings()
    jobs = [StudyJob(settings, 0, f"c #{i}", {"seed": i}, i) for i in range(3)]
    found: list[tuple[str, bool]] = []
    barrier = threading.Barrier(len(stores))

    def submit(store: Store) -> None:
        barrier.wait()
        made, created = store.create_study("c", {}, "seed", jobs, idempotency_key="same")
        found.append((made.id, created))

    threads = [threading.Thread(target=submit, args=(store,)) for store in stores]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    try:
        assert len({study_id for study_id, _ in found}) == 1 and len(found) == 4
        assert sorted(created for _, created in found) == [False, False, False, True]
        assert rows(stores[0]) == (1, 3, 3)
    finally:
        for store in stores:
            store.close()


def test_a_study_whose_last_job_fails_to_insert_creates_nothing(client: TestClient) -> None:
    """The database refuses the last job (its priority does not fit an integer column): the
    study and the jobs inserted before it are rolled back with it."""
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    create(client, study())
    before = rows(store)
    settings = StudyCreate.model_validate(study()).base.to_settings()
    jobs = [StudyJob(settings, 0, f"t #{i}", {"seed": i}, i) for i in range(3)]
    jobs.append(StudyJob(settings, 2**70, "t #3", {"seed": 3}, 3))
    with pytest.raises(Exception):  # noqa: B017 (the driver's own error)
        store.create_study("t", {"name": "t"}, "seed", jobs, idempotency_key="t1")
    assert rows(store) == before == (1, 1, 1)
    # the same jobs without the bad one are created, all of them, under the same key
    made, created = store.create_study("t", {"name": "t"}, "seed", jobs[:3], idempotency_key="t1")
    assert created and [j.variant_index for j in made.jobs] == [0, 1, 2]
    assert rows(store) == (2, 4, 4)


# --- reading, listing, cancelling -----------------------------------------------------------


def test_a_study_read_has_an_etag_304_and_a_long_poll(client: TestClient) -> None:
    made = create(client, study(replicates=2))
    path = f"/v1/studies/{made['id']}"
    first = client.get(path)
    assert first.status_code == 200 and first.json() == made
    etag = first.headers["etag"]
    assert first.headers["cache-control"] == "no-cache"
    unchanged = client.get(path, headers={"If-None-Match": etag})
    assert unchanged.status_code == 304 and unchanged.content == b""
    started = time.monotonic()
    held = client.get(path, params={"wait": 0.6}, headers={"If-None-Match": etag})
    assert held.status_code == 304 and time.monotonic() - started >= 0.5

    def cancel_soon() -> None:
        time.sleep(0.5)
        client.post(f"/v1/jobs/{made['jobs'][1]['job_id']}/cancel")

    thread = threading.Thread(target=cancel_soon)
    thread.start()
    started = time.monotonic()
    changed = client.get(path, params={"wait": 20}, headers={"If-None-Match": etag})
    waited = time.monotonic() - started
    thread.join()
    assert changed.status_code == 200 and changed.headers["etag"] != etag
    assert 0.4 < waited < 10
    answer = changed.json()
    assert answer["status"] == "running"  # one finished (cancelled), one queued
    assert answer["counts"]["cancelled"] == 1 and answer["counts"]["queued"] == 1
    assert [j["status"] for j in answer["jobs"]] == ["queued", "cancelled"]


def test_unknown_studies_are_404(client: TestClient) -> None:
    for path in ("/v1/studies/" + "0" * 32, "/v1/studies/nope"):
        response = client.get(path)
        assert response.status_code == 404 and "no study" in response.json()["detail"]
    assert client.post("/v1/studies/" + "0" * 32 + "/cancel").status_code == 404


def test_cancel_cancels_every_unfinished_job(client: TestClient) -> None:
    made = create(client, study(replicates=3))
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    claim = store.claim_next_job("w1", lease_seconds=60)
    assert claim is not None
    running = claim.job.id
    store.request_cancel(made["jobs"][2]["job_id"])  # one cancelled on its own before
    response = client.post(f"/v1/studies/{made['id']}/cancel")
    assert response.status_code == 200, response.text
    answer = response.json()
    states = {j["job_id"]: j["status"] for j in answer["jobs"]}
    assert states[running] == "running"  # stops after its current generation
    assert sorted(states.values()) == ["cancelled", "cancelled", "running"]
    assert answer["status"] == "running"
    assert client.get(f"/v1/jobs/{running}").json()["cancel_requested"] is True
    store.cancel_running(claim)
    final = client.get(f"/v1/studies/{made['id']}").json()
    assert final["status"] == "cancelled" and final["counts"]["cancelled"] == 3
    assert final["finished_at"] is not None and final["eta_seconds"] == 0.0
    again = client.post(f"/v1/studies/{made['id']}/cancel")
    assert again.status_code == 409 and "nothing left to cancel" in again.json()["detail"]


def test_the_study_list_filters_and_pages(client: TestClient) -> None:
    first = create(client, study(name="Mass one", replicates=2))
    second = create(client, study(name="terrain", replicates=1))
    third = create(client, study(name="mass two"))
    client.post(f"/v1/studies/{second['id']}/cancel")

    def ids(**params: Any) -> tuple[list[str], int]:
        page = client.get("/v1/studies", params=params).json()
        return [s["id"] for s in page["data"]], page["count"]

    assert ids() == ([third["id"], second["id"], first["id"]], 3)  # newest first
    assert ids(status="queued") == ([third["id"], first["id"]], 2)
    assert ids(status="cancelled") == ([second["id"]], 1)
    assert ids(status="running") == ([], 0)
    assert ids(name="MASS") == ([third["id"], first["id"]], 2)  # contained, case aside
    assert ids(name="%") == ([], 0)  # a LIKE wildcard is a character
    assert ids(limit=1, offset=1) == ([second["id"]], 3)
    assert ids(status="queued", limit=1, offset=1) == ([first["id"]], 2)
    page = client.get("/v1/studies", params={"limit": 1}).json()
    alone = client.get(f"/v1/studies/{third['id']}").json()
    assert page["offset"] == 0 and page["limit"] == 1
    assert page["data"][0] == {k: v for k, v in alone.items() if k != "jobs"}  # all but its jobs
    for bad in ({"status": "done"}, {"limit": 0}, {"limit": 101}, {"offset": -1}):
        assert client.get("/v1/studies", params=bad).status_code == 422
    etag = client.get("/v1/studies").headers["etag"]
    assert client.get("/v1/studies", headers={"If-None-Match": etag}).status_code == 304
    client.post(f"/v1/studies/{first['id']}/cancel")
    assert client.get("/v1/studies", headers={"If-None-Match": etag}).status_code == 200


def test_the_job_list_filters_by_study(client: TestClient) -> None:
    made = create(client, study(replicates=3))
    create(client, study(replicates=2))
    client.post("/v1/jobs", json=BASE)
    page = client.get("/v1/jobs", params={"study": made["id"]}).json()
    assert page["count"] == 3
    assert {j["id"] for j in page["data"]} == {j["job_id"] for j in made["jobs"]}
    assert all(j["study_id"] == made["id"] for j in page["data"])
    assert client.get("/v1/jobs").json()["count"] == 6
    for other in ("0" * 32, "nope", "\x00"):
        assert client.get("/v1/jobs", params={"study": other}).json()["count"] == 0
    status = client.get("/v1/jobs", params={"study": made["id"], "status": "cancelled"}).json()
    assert status["count"] == 0


def test_the_queue_claims_study_jobs_as_any_job(client: TestClient) -> None:
    """Nothing in claiming knows studies: priority and submission order decide."""
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    lone = client.post("/v1/jobs", json={**BASE, "priority": 1}).json()
    made = create(client, study(replicates=2))
    claimed = [store.claim_next_job(f"w{i}", lease_seconds=60) for i in range(4)]
    order = [c.job.id if c else None for c in claimed]
    assert order == [lone["id"], *(j["job_id"] for j in made["jobs"]), None]
    assert all(c is None or c.job.status == JobStatus.RUNNING for c in claimed)


def test_nothing_of_the_queue_knows_studies() -> None:
    """The state machine, claiming and leases are written without studies (a study's jobs are
    queued, claimed and run as any job: the test above)."""
    import inspect

    from service import queue
    from service.store import leases

    for module in (queue, leases):
        assert "stud" not in inspect.getsource(module).lower(), module.__name__
