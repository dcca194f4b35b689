"""The upgrades to the generic queue (revision 0004_generic_queue), to studies (0005_studies)
and to operations (0006_operations) keep every job.

A database written by the release at revision 0002 (``fixtures/release_0002.json``: its rows
as that release's store and API wrote them, and its API answers; see ``make_release_0002.py``)
is upgraded; then every answer about its jobs is the one that release gave, byte for byte (but
for the figures per terrain that revision 0003_terrains added: one terrain, the record's own
figures, for every job of the release; and a job record's ``study_id`` and ``variant``, which
0005_studies added: null, as none of them belongs to a study; and the ``submitted_by`` of a
job's and an analysis's record, which 0006_operations added: null, as tokens came later), and
its queued job, and the running one whose worker is gone, are claimed and run to success by the
job worker. A downgrade brings every row back as it was. On SQLite and PostgreSQL."""

from __future__ import annotations

import csv
import io
import json
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from alembic import command
from fastapi.testclient import TestClient
from sqlalchemy import DateTime, Engine, MetaData, Table, func, select, text
from subprocesses import upgraded

from service import db
from service.app import create_app
from service.jobworker import JobWorker
from service.records import JobStatus
from service.settings import ServiceSettings
from service.store import Store
from worker.analyses.trajectory import TRACE_RUNS

FIXTURE = Path(__file__).parent / "fixtures" / "release_0002.json"
RELEASE: dict[str, Any] = json.loads(FIXTURE.read_text())
#: Parents first (every other table references jobs).
TABLES = ("jobs", "attempts", "generations", "checkpoints", "genomes", "idempotency_keys")


def _typed(table: Table, row: dict[str, Any]) -> dict[str, Any]:
    """A dumped row with its datetimes back (UTC, as the release stored them)."""
    out = dict(row)
    for column in table.columns:
        if isinstance(column.type, DateTime) and out[column.name] is not None:
            out[column.name] = datetime.fromisoformat(out[column.name]).replace(tzinfo=UTC)
    return out


#: The columns the best's CSV gained since the release (terrain sets, revision 0003_terrains).
TERRAIN_COLUMNS = (
    "aggregate",
    "terrain_step_heights",
    "terrain_success_rates",
    "terrain_mean_recoveries",
)


#: The keys a job record gained with studies (revision 0005_studies): null for the release's.
STUDY_KEYS = ("study_id", "variant")
#: The key a job's and an analysis's record gained with tokens (revision 0006_operations): null
#: for the release's (nothing recorded who submitted them).
SUBMITTER_KEY = "submitted_by"


def as_released(body: str, kind: str) -> str:
    """An answer less what was added to it since the release — the figures per terrain, which
    for a job of the release (one terrain, flat ground in the fixture) must be one terrain with
    the record's own figures, and a job record's study keys and a record's submitter, which
    must be null — in a canonical form (JSON re-dumped, CSV re-joined)."""
    if kind == "text/csv":
        rows = list(csv.DictReader(io.StringIO(body)))
        for row in rows:
            if "aggregate" in row:
                assert row["aggregate"] == "mean" and row["terrain_step_heights"] == "0.0"
                assert float(row["terrain_success_rates"]) == float(row["success_rate"])
                assert float(row["terrain_mean_recoveries"]) == float(row["mean_recovery"])
        return json.dumps([{k: v for k, v in r.items() if k not in TERRAIN_COLUMNS} for r in rows])
    data = json.loads(body)
    _drop_terrains(data)
    _drop_study_keys(data)
    _drop_submitters(data)
    return json.dumps(data, sort_keys=True)


def released_budgets(body: str, kind: str) -> str:
    """An answer with each trajectory's work budget as the release computed it: since issue 23
    it counts the second run :func:`sim.trace` may make of each start (``TRACE_RUNS``)."""
    if kind != "application/json":
        return body
    data = json.loads(body)
    for item in data.get("data", [data]) if isinstance(data, dict) else []:
        if isinstance(item, dict) and item.get("kind") == "trajectory" and "budget" in item:
            budget = item["budget"]
            budget["lanes"] -= (TRACE_RUNS - 1) * len(item["spec"]["starts"])
            budget["lane_steps"] = budget["lanes"] * budget["steps_per_lane"]
    return json.dumps(data)


def _drop_terrains(data: Any) -> None:
    """Remove every ``terrains`` list of ``data`` after checking it is the record's one terrain."""
    if isinstance(data, list):
        for item in data:
            _drop_terrains(item)
    elif isinstance(data, dict):
        terrains = data.pop("terrains", None)
        if terrains is not None:
            success = data.get("success_rate", data.get("best_success_rate"))
            recovery = data.get("mean_recovery", data.get("best_mean_recovery"))
            assert terrains == [
                {"step_height": 0.0, "success_rate": success, "mean_recovery": recovery}
            ]
        for value in data.values():
            _drop_terrains(value)


def _drop_study_keys(data: Any) -> None:
    """Remove the :data:`STUDY_KEYS` of every job record of ``data`` after checking they are
    null (and present together: a job record has both)."""
    if isinstance(data, list):
        for item in data:
            _drop_study_keys(item)
    elif isinstance(data, dict):
        if "study_id" in data or "variant" in data:
            assert {key: data.pop(key) for key in STUDY_KEYS} == dict.fromkeys(STUDY_KEYS)
        for value in data.values():
            _drop_study_keys(value)


def _drop_submitters(data: Any) -> None:
    """Remove the :data:`SUBMITTER_KEY` of every record of ``data`` after checking it is null."""
    if isinstance(data, list):
        for item in data:
            _drop_submitters(item)
    elif isinstance(data, dict):
        if SUBMITTER_KEY in data:
            assert data.pop(SUBMITTER_KEY) is None
        for value in data.values():
            _drop_submitters(value)


def write_release(url: str) -> None:
    """A database at the release's revision holding the release's rows, inserted as they are."""
    upgraded(url, RELEASE["revision"])
    engine = db.make_engine(url)
    metadata = MetaData()
    metadata.reflect(engine)
    with db.writer(engine).begin() as connection:
        for name in TABLES:
            table = metadata.tables[name]
            connection.execute(table.insert(), [_typed(table, r) for r in RELEASE["rows"][name]])
        if engine.dialect.name == "postgresql":  # the serial keys continue after the rows
            for name, key in (("jobs", "seq"), ("genomes", "pk")):
                serial = f"pg_get_serial_sequence('{name}', '{key}')"
                last = f"(SELECT max({key}) FROM {name})"
                connection.execute(text(f"SELECT setval({serial}, {last})"))
    engine.dispose()


def counts(url: str) -> dict[str, int]:
    engine = db.make_engine(url)
    metadata = MetaData()
    metadata.reflect(engine)
    with engine.connect() as connection:
        found = {
            name: connection.scalar(select(func.count()).select_from(metadata.tables[name])) or 0
            for name in TABLES
        }
    engine.dispose()
    return found


def test_the_release_fixture_has_every_kind_of_job() -> None:
    jobs = RELEASE["rows"]["jobs"]
    states = {(job["kind"], job["status"]) for job in jobs}
    assert {("evolution", s) for s in JobStatus} <= states
    kinds = ("stability_map", "step_sweep", "ablation", "trajectory")
    assert {(kind, "succeeded") for kind in kinds} <= states
    assert all(RELEASE["rows"][name] for name in TABLES)


def test_upgrade_keeps_every_answer_and_the_queued_job_runs(database_url: str) -> None:
    write_release(database_url)
    before = counts(database_url)
    assert before == {name: len(RELEASE["rows"][name]) for name in TABLES}
    upgraded(database_url)
    assert counts(database_url) == before  # nothing cascaded away
    with TestClient(create_app(ServiceSettings(database_url=database_url))) as client:
        for path, expected in RELEASE["answers"].items():
            response = client.get(path)
            kind = response.headers.get("content-type", "").split(";")[0]
            answer = {"status": response.status_code, "type": kind, "body": response.text}
            if answer != expected:  # only by what was added since: the figures per terrain
                answer["body"] = as_released(released_budgets(response.text, kind), kind)
                expected = {**expected, "body": as_released(expected["body"], kind)}
            assert answer == expected, path
        store: Store = client.app.state.store  # type: ignore[attr-defined]
        JobWorker(store, ServiceSettings(), workers="local").run(until_idle=True)
        ids = RELEASE["ids"]
        for name in ("queued", "running"):
            job = client.get(f"/v1/jobs/{ids[name]}").json()
            assert job["status"] == "succeeded", (name, job)
            assert (
                job["progress"]["generation"] == job["progress"]["total"] == 2 + (name == "running")
            )
            generations = client.get(f"/v1/jobs/{ids[name]}/generations").json()
            assert [g["generation"] for g in generations["data"]] == list(
                range(job["progress"]["total"])
            )
            assert client.get(f"/v1/jobs/{ids[name]}/plots/stability_map.png").status_code == 200
        resumed = client.get(f"/v1/jobs/{ids['running']}").json()
        assert [a["outcome"] for a in resumed["attempts"]] == [
            "failed",
            "lease_expired",
            "succeeded",
        ]
        assert resumed["attempts"][-1]["start_generation"] == 1  # from its checkpoint
        again = client.post("/v1/analyses", json={"kind": "stability_map", "job_id": ids["queued"]})
        assert again.status_code == 201
        base = {"mode": "online", "criterion": "success_rate", "generations": 1}
        study = client.post("/v1/studies", json={"name": "after", "base": base, "replicates": 2})
        assert study.status_code == 201, study.text
        listed = client.get("/v1/jobs", params={"study": study.json()["id"]}).json()
        assert [job["variant"] for job in listed["data"]] == [{"seed": 1}, {"seed": 0}]


def test_downgrade_brings_the_rows_back(database_url: str) -> None:
    write_release(database_url)
    upgraded(database_url)
    engine = db.make_engine(database_url)
    config = db.alembic_config()
    with db.writer(engine).connect() as connection, connection.begin():
        config.attributes["connection"] = connection
        command.downgrade(config, RELEASE["revision"])
    assert db.current_revision(engine) == RELEASE["revision"]
    assert rows(engine) == RELEASE["rows"]
    engine.dispose()


def rows(engine: Engine) -> dict[str, list[dict[str, Any]]]:
    """Every row of the release's tables, as the fixture has them (datetimes: UTC, ISO)."""
    metadata = MetaData()
    metadata.reflect(engine)
    found = {}
    with engine.connect() as connection:
        for name in TABLES:
            table = metadata.tables[name]
            query = select(table).order_by(*table.primary_key.columns)
            found[name] = [
                {k: _plain(v) for k, v in r._mapping.items()} for r in connection.execute(query)
            ]
    return found


def _plain(value: Any) -> Any:
    if isinstance(value, datetime):
        return (
            value.astimezone(UTC).replace(tzinfo=None).isoformat()
            if value.tzinfo
            else value.isoformat()
        )
    return value
