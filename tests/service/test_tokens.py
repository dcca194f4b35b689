"""People's tokens in the store (a token shown once, kept as its SHA-256; names; revocation;
``last_used_at`` at most once a minute) and a submit token's quotas through the API on both
backends: 429 past its queued and running jobs (a study's jobs counted together, atomic with the
insert: threads racing at the limit admit exactly the quota), 422 past its work budget."""

from __future__ import annotations

import hashlib
import threading
from collections.abc import Callable, Iterator
from dataclasses import replace
from typing import Any

import pytest
from fastapi.testclient import TestClient
from service_helpers import Clock
from sqlalchemy import event, select
from subprocesses import upgraded

from service.app import create_app
from service.choices import Role
from service.models import JobRow, TokenRow
from service.settings import ServiceSettings
from service.store import (
    KEEP,
    NotYoursError,
    QuotaExceededError,
    Store,
    StudyJob,
    TokenExistsError,
    TokenNotFoundError,
)
from service.store.tokens import TOUCH_SECONDS
from worker.settings import EvolutionSettings

GRID = {"angles": {"min": 60, "max": 80, "count": 2},
        "stiffness": {"min": 1e4, "max": 4e4, "count": 2}}  # fmt: skip
JOB = {"mode": "online", "criterion": "success_rate", "generations": 1, "population": 4,
       "seed": 4, "grid": GRID, "scenario": {"t_max": 1}}  # fmt: skip
GENOME = [0, 1, 0, 0.927211, 0.3963, 0, 1, 1, 0.0400397, 0.718711]
ANALYSIS = {"kind": "stability_map", "genome": GENOME, "mode": "online", "grid": GRID,
            "scenario": {"t_max": 1}}  # fmt: skip


def sha256(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def test_a_token_is_returned_once_and_kept_only_as_its_hash(store: Store) -> None:
    record, token = store.create_token("alice", Role.SUBMIT, max_active_jobs=3)
    assert len(token) >= 43 and record.name == "alice" and record.role == Role.SUBMIT
    with store.engine.connect() as connection:
        (row,) = connection.execute(select(TokenRow)).all()
    assert row.token_hash == sha256(token) and token not in [str(v) for v in row]
    assert store.token_by_hash(sha256(token)) == replace(record, touch_due=True)
    assert store.token_by_hash(sha256(token + "x")) is None
    assert store.token_by_hash("short") is None
    listed = store.list_tokens()
    assert listed == [record] and not hasattr(listed[0], "token_hash")
    _, other = store.create_token("bob", Role.READ)
    assert other != token


def test_names_are_checked_and_never_reused(store: Store) -> None:
    for bad in ("", "a" * 101, "api-token", "two words", "-lead", "ünï", "a/b", "a\x00"):
        with pytest.raises(ValueError):
            store.create_token(bad, Role.READ)
    assert store.create_token("a" * 100, Role.READ)[0].name == "a" * 100
    store.create_token("carol@lab.example", Role.ADMIN)
    store.revoke_token("carol@lab.example")
    with pytest.raises(TokenExistsError):
        store.create_token("carol@lab.example", Role.ADMIN)
    with pytest.raises(TokenNotFoundError):
        store.revoke_token("nobody")
    assert [t.name for t in store.list_tokens()] == ["a" * 100, "carol@lab.example"]


def test_quotas_are_a_submit_tokens(store: Store) -> None:
    for role in (Role.READ, Role.ADMIN):
        with pytest.raises(ValueError, match="quotas are a submit token's"):
            store.create_token(f"x-{role}", role, max_active_jobs=1)
    store.create_token("dana", Role.SUBMIT, max_active_jobs=2, max_job_lane_steps=1e9)
    changed = store.set_token_quota("dana", max_active_jobs=None)
    assert (changed.max_active_jobs, changed.max_job_lane_steps) == (None, 1e9)
    changed = store.set_token_quota("dana", max_active_jobs=0, max_job_lane_steps=KEEP)
    assert (changed.max_active_jobs, changed.max_job_lane_steps) == (0, 1e9)
    with pytest.raises(ValueError):
        store.set_token_quota("dana", max_active_jobs=-1)
    for steps in (0.0, float("inf"), float("nan")):
        with pytest.raises(ValueError):
            store.set_token_quota("dana", max_job_lane_steps=steps)


def test_the_service_closes_with_its_first_token_and_stays_closed(store: Store) -> None:
    assert not store.has_tokens()
    store.create_token("eve", Role.READ)
    store.revoke_token("eve")
    assert store.has_tokens()  # revoked, but the service stays closed
    assert Store(store.engine).has_tokens()  # a new process sees it too


def test_last_used_is_written_at_most_once_a_minute(store: Store, clock: Clock) -> None:
    record, token = store.create_token("finn", Role.READ)
    found = store.token_by_hash(sha256(token))
    assert found is not None and found.touch_due and found.last_used_at is None
    store.touch_token(record.seq)
    first = store.get_token("finn").last_used_at
    assert first is not None
    found = store.token_by_hash(sha256(token))
    assert found is not None and not found.touch_due
    store.touch_token(record.seq)  # too soon: nothing written
    assert store.get_token("finn").last_used_at == first
    clock.advance(TOUCH_SECONDS - 5)
    assert not store.token_by_hash(sha256(token)).touch_due  # type: ignore[union-attr]
    clock.advance(10)
    assert store.token_by_hash(sha256(token)).touch_due  # type: ignore[union-attr]
    store.touch_token(record.seq)
    later = store.get_token("finn").last_used_at
    assert later is not None and later > first


def test_requests_do_not_write_the_last_use_each_time(tmp_path: Any) -> None:
    settings = ServiceSettings(database_url=upgraded(f"sqlite:///{tmp_path / 'use.db'}"))
    with TestClient(create_app(settings)) as client:
        store: Store = client.app.state.store  # type: ignore[attr-defined]
        _, token = store.create_token("gus", Role.READ)
        writes: list[str] = []

        def count(conn: Any, cursor: Any, statement: str, *args: Any) -> None:
            if statement.lstrip().upper().startswith("UPDATE TOKENS"):
                writes.append(statement)

        event.listen(store.engine, "before_cursor_execute", count)
        bearer = {"Authorization": f"Bearer {token}"}
        assert client.get("/v1/me", headers=bearer).json()["name"] == "gus"
        first = store.get_token("gus").last_used_at
        assert first is not None and len(writes) == 1
        for _ in range(5):
            assert client.get("/v1/jobs", headers=bearer).status_code == 200
        assert store.get_token("gus").last_used_at == first and len(writes) == 1


def test_a_cancel_by_name_is_refused_for_someone_elses(
    store: Store, small_settings: Callable[..., EvolutionSettings]
) -> None:
    job, _ = store.create_job(small_settings(), submitted_by="alice")
    with pytest.raises(NotYoursError):
        store.request_cancel(job.id, by="bob")
    assert store.request_cancel(job.id, by="alice").cancel_requested
    study_jobs = [StudyJob(small_settings(seed=s), 0, f"s #{s}", {"seed": s}, s) for s in (0, 1)]
    study, _ = store.create_study("s", {}, "seed", study_jobs, submitted_by="alice")
    with store.engine.connect() as connection:
        owners = connection.scalars(
            select(JobRow.submitted_by).where(JobRow.study_id == study.id)
        ).all()
    assert owners == ["alice", "alice"]  # a study's jobs carry its submitter
    with pytest.raises(NotYoursError):
        store.cancel_study(study.id, by="bob")
    store.cancel_study(study.id, by=None)  # an admin's


@pytest.fixture
def quota_client(database_url: str) -> Iterator[TestClient]:
    settings = ServiceSettings(database_url=upgraded(database_url))
    with TestClient(create_app(settings)) as client:
        yield client


def bearer(client: TestClient, name: str, role: Role = Role.SUBMIT, **quota: Any) -> dict[str, str]:
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    return {"Authorization": f"Bearer {store.create_token(name, role, **quota)[1]}"}


def test_a_submit_tokens_active_jobs_are_held_to_its_quota(quota_client: TestClient) -> None:
    client = quota_client
    alice = bearer(client, "alice", max_active_jobs=3)
    admin = bearer(client, "root", Role.ADMIN)
    first = client.post("/v1/jobs", json=JOB, headers={**alice, "Idempotency-Key": "k1"})
    assert first.status_code == 201, first.text
    assert client.post("/v1/analyses", json=ANALYSIS, headers=alice).status_code == 201
    study = {"name": "two", "base": JOB, "replicates": 2}
    refused = client.post("/v1/studies", json=study, headers=alice)
    assert refused.status_code == 429, refused.text
    detail = refused.json()["detail"]
    assert "'alice'" in detail and "at most 3" in detail and "max_active_jobs" in detail
    assert "holds 2" in detail and "adds 2 jobs" in detail
    assert client.post("/v1/jobs", json=JOB, headers=alice).status_code == 201
    refused = client.post("/v1/jobs", json=JOB, headers=alice)
    assert refused.status_code == 429 and "holds 3 and this adds 1 job" in refused.json()["detail"]
    again = client.post("/v1/jobs", json=JOB, headers={**alice, "Idempotency-Key": "k1"})
    assert again.status_code == 201 and again.headers["Idempotent-Replayed"] == "true"
    assert client.post("/v1/jobs", json=JOB, headers=admin).status_code == 201  # no quota
    job_id = first.json()["id"]
    assert client.post(f"/v1/jobs/{job_id}/cancel", headers=alice).status_code == 200
    assert client.post("/v1/jobs", json=JOB, headers=alice).status_code == 201
    store: Store = client.app.state.store  # type: ignore[attr-defined]
    store.set_token_quota("alice", max_active_jobs=None)
    assert client.post("/v1/studies", json=study, headers=alice).status_code == 201


def test_a_submit_tokens_job_budget_is_held_to_its_quota(quota_client: TestClient) -> None:
    client = quota_client
    budget = client.post("/v1/jobs", json=JOB, headers=bearer(client, "probe", Role.ADMIN))
    lane_steps = budget.json()["budget"]["lane_steps"]
    small = bearer(client, "small", max_job_lane_steps=lane_steps / 2)
    roomy = bearer(client, "roomy", max_job_lane_steps=lane_steps)
    big_analysis = {**ANALYSIS, "scenario": {"t_max": 100}}
    for path, body in (("/v1/jobs", JOB), ("/v1/analyses", big_analysis)):
        refused = client.post(path, json=body, headers=small)
        assert refused.status_code == 422, refused.text
        (error,) = refused.json()["detail"]
        assert error["loc"] == ["body"] and error["ctx"]["limit"] == lane_steps / 2
        assert "the quota max_job_lane_steps of the token 'small'" in error["msg"]
    assert client.post("/v1/jobs", json=JOB, headers=roomy).status_code == 201
    study = {"name": "big", "base": JOB, "vary": {"generations": [1, 3]}}
    refused = client.post("/v1/studies", json=study, headers=roomy)
    assert refused.status_code == 422, refused.text
    (error,) = refused.json()["detail"]
    assert error["loc"] == ["body", "vary", 1] and error["ctx"]["limit"] == lane_steps
    assert "max_job_lane_steps of the token 'roomy'" in error["msg"]


def test_racing_submissions_at_the_quota_admit_exactly_the_quota(
    store: Store, small_settings: Callable[..., EvolutionSettings]
) -> None:
    """Threads submitting together, one job or a study of two each, for a token one job short
    of its quota of five: as many as fit are admitted, never more (both backends; PostgreSQL
    holds the token's row locked from the count to the commit)."""
    store.create_token("hal", Role.SUBMIT, max_active_jobs=5)
    settings = small_settings()
    for _ in range(4):
        store.create_job(settings, submitted_by="hal", quota=5)
    threads, start = 8, threading.Barrier(8)
    admitted: list[int] = []
    refused: list[QuotaExceededError] = []

    def submit(index: int) -> None:
        start.wait()
        try:
            if index % 2:
                store.create_job(settings, submitted_by="hal", quota=5)
                admitted.append(1)
            else:
                jobs = [StudyJob(settings, 0, f"s{index} #{i}", {"seed": i}, i) for i in (0, 1)]
                store.create_study(f"s{index}", {}, "seed", jobs, submitted_by="hal", quota=5)
                admitted.append(2)
        except QuotaExceededError as exc:
            refused.append(exc)

    workers = [threading.Thread(target=submit, args=(i,)) for i in range(threads)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join()
    assert admitted == [1] and len(refused) == threads - 1
    _, active = store.list_jobs()
    assert active == 5
