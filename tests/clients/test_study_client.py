"""``SlipevoClient``'s study operations against a real ``slipevo serve`` and job worker, on
SQLite and on PostgreSQL (when ``SLIPEVO_TEST_POSTGRES_URL`` is set; each run in a schema of
its own)."""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from live_service import TINY_JOB, processes_in, start_service
from sqlalchemy import create_engine, make_url, text

from clients.client import SlipevoClient, SlipevoError
from service.records import JobStatus, StudyStatus
from service.schemas.jobs import JobCreate
from service.schemas.studies import StudyCreate, StudyPublic
from service.schemas.summaries import StudySummaryPublic

pytestmark = pytest.mark.slow

#: A tiny base job: TINY_JOB with population 4 (2 generations, a 4 × 4 grid, 10 s runs).
BASE: dict[str, Any] = {**TINY_JOB, "population": 4, "scenario": {"t_max": 5}}


@pytest.fixture(scope="module", params=["sqlite", "postgresql"])
def service_url(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[str]:
    """``slipevo serve`` and a local job worker on SQLite, or on a fresh PostgreSQL schema."""
    folder = tmp_path_factory.mktemp(f"service-{request.param}")
    if request.param == "sqlite":
        database, drop = f"sqlite:///{folder / 'slipevo.db'}", None
    else:
        database, drop = postgres_schema()
    processes = processes_in(folder)
    try:
        yield start_service(processes, database, "--workers", "local")
    finally:
        processes.stop_all()
        if drop is not None:
            drop()


def postgres_schema() -> tuple[str, Any]:
    """A URL on a new schema of the test PostgreSQL server and a function dropping it (the test
    is skipped without ``SLIPEVO_TEST_POSTGRES_URL``)."""
    base = os.environ.get("SLIPEVO_TEST_POSTGRES_URL")
    if not base:
        pytest.skip("SLIPEVO_TEST_POSTGRES_URL is not set: the PostgreSQL variant is skipped")
    schema = f"slipevo_test_{uuid.uuid4().hex[:12]}"
    admin = create_engine(base)
    with admin.begin() as connection:
        connection.execute(text(f'CREATE SCHEMA "{schema}"'))

    def drop() -> None:
        with admin.begin() as connection:
            connection.execute(text(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE'))
        admin.dispose()

    url = make_url(base).update_query_dict({"options": f"-csearch_path={schema}"})
    return url.render_as_string(hide_password=False), drop


@pytest.fixture(scope="module")
def api(service_url: str) -> Any:
    with SlipevoClient(service_url, timeout=10) as client:
        yield client


@pytest.fixture(scope="module")
def followed(api: SlipevoClient) -> tuple[StudyPublic, list[StudyPublic], list[httpx.Request]]:
    """A study of 2 masses × 2 seeds, from a StudyCreate; followed with ``wait_study``; what
    ``on_change`` saw and the requests sent."""
    request = StudyCreate(
        name="masses",
        base=JobCreate.model_validate(BASE),
        vary={"body.mass": [70, 90]},
        replicates=2,
    )
    study = api.submit_study(request, idempotency_key="masses-1")
    assert study.status == StudyStatus.QUEUED and study.variants == 4
    seen: list[StudyPublic] = []
    sent: list[httpx.Request] = []
    api.http.event_hooks["request"].append(sent.append)
    try:
        final = api.wait_study(study.id, on_change=seen.append, poll=10, timeout=300)
    finally:
        api.http.event_hooks["request"].remove(sent.append)
    return final, seen, sent


def test_wait_study_returns_the_final_study(
    followed: tuple[StudyPublic, list[StudyPublic], list[httpx.Request]],
) -> None:
    final, seen, _ = followed
    assert final.status == StudyStatus.SUCCEEDED
    assert final.counts[JobStatus.SUCCEEDED] == 4
    assert final.progress.generation == final.progress.total == 8
    assert seen[-1] == final
    done = [s.progress.generation for s in seen]
    assert done == sorted(done)
    states = [tuple((j.status, j.progress.generation) for j in s.jobs) for s in seen]
    assert len(set(states)) == len(states)  # called only when a job changed
    assert [j.variant for j in final.jobs] == [
        {"body.mass": 70, "seed": 3}, {"body.mass": 70, "seed": 4},
        {"body.mass": 90, "seed": 3}, {"body.mass": 90, "seed": 4},
    ]  # fmt: skip


def test_wait_study_long_polls(
    followed: tuple[StudyPublic, list[StudyPublic], list[httpx.Request]],
) -> None:
    final, _, sent = followed
    reads = [r for r in sent if r.method == "GET" and r.url.path == f"/v1/studies/{final.id}"]
    assert len(reads) >= 2 and "if-none-match" not in reads[0].headers
    for read in reads[1:]:
        assert read.headers["if-none-match"].startswith('"')
        assert float(read.url.params["wait"]) > 0


def test_study_and_studies(api: SlipevoClient, service_url: str, followed: Any) -> None:
    final = followed[0]
    assert api.study(final.id) == final
    raw = httpx.get(f"{service_url}/v1/studies/{final.id}").json()
    assert api.study(final.id).model_dump(mode="json") == raw
    succeeded = api.studies(status="succeeded", limit=100)
    assert final.id in [s.id for s in succeeded.data]
    assert all(s.status == StudyStatus.SUCCEEDED for s in succeeded.data)
    assert final.id not in [s.id for s in api.studies(status=StudyStatus.QUEUED).data]
    assert final.id in [s.id for s in api.studies(name="MASS").data]
    assert final.id not in [s.id for s in api.studies(name="long").data]
    page = api.studies(offset=0, limit=1)
    assert page.limit == 1 and len(page.data) == 1 and page.count >= 1


def test_idempotent_submit(api: SlipevoClient, followed: Any) -> None:
    final = followed[0]
    again = api.submit_study(final.request, idempotency_key="masses-1")
    assert again.id == final.id
    with pytest.raises(SlipevoError) as conflict:
        api.submit_study(
            {**final.request.model_dump(mode="json"), "replicates": 3}, idempotency_key="masses-1"
        )
    assert conflict.value.status == 422 and "masses-1" in conflict.value.message


def test_summary_typed_and_as_text(api: SlipevoClient, service_url: str, followed: Any) -> None:
    final = followed[0]
    path = f"{service_url}/v1/studies/{final.id}/summary"
    summary = api.study_summary(final.id)
    assert isinstance(summary, StudySummaryPublic)
    assert summary.model_dump(mode="json") == httpx.get(path).json()
    assert summary.complete and summary.runs_finished == 4 and len(summary.groups) == 2
    other = api.study_summary(final.id, reference=1)
    assert other.reference == 1 and other.groups[1].versus_reference is None
    csv = api.study_summary_text(final.id)
    assert csv == httpx.get(path, params={"format": "csv"}).text
    assert api.study_summary_text(final.id, "json", reference=1).startswith("{\n")
    with pytest.raises(ValueError, match="format"):
        api.study_summary_text(final.id, "xml")


def test_study_best_is_the_best_runs_job_best(api: SlipevoClient, followed: Any) -> None:
    final = followed[0]
    summary = api.study_summary(final.id)
    assert summary.best is not None
    best = api.study_best(final.id)
    assert best == api.best(summary.best.job_id)
    assert best.job_id in [j.job_id for j in final.jobs]
    top = max((j.best for j in final.jobs if j.best is not None),
              key=lambda b: (b.success_rate, -b.mean_recovery))  # fmt: skip
    assert (best.success_rate, best.mean_recovery) == (top.success_rate, top.mean_recovery)
    assert api.study_best_text(final.id, "csv") == api.best_text(best.job_id, "csv")


def test_study_plots(api: SlipevoClient, followed: Any) -> None:
    final = followed[0]
    assert api.study_plot(final.id, "curves").startswith(b"\x89PNG\r\n\x1a\n")
    assert b"<svg" in api.study_plot(final.id, "boxes", "svg")


def test_cancel_study(api: SlipevoClient) -> None:
    study = api.submit_study(
        name="long", base={**BASE, "generations": 300}, vary={"body.mass": [70, 80]}
    )
    cancelled = api.cancel_study(study.id)
    assert cancelled.id == study.id
    final = api.wait_study(study.id, poll=0.2, timeout=120)
    assert final.status == StudyStatus.CANCELLED
    assert final.counts[JobStatus.CANCELLED] == 2


def test_errors(api: SlipevoClient) -> None:
    with pytest.raises(SlipevoError) as missing:
        api.study("nope")
    assert missing.value.status == 404
    with pytest.raises(SlipevoError) as invalid:
        api.submit_study(name="bad", base=BASE, vary={"body.mass": [70, -1]})
    assert invalid.value.status == 422
    assert "variant 1" in invalid.value.message and "body.mass" in invalid.value.message
