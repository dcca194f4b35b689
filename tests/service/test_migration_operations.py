"""Revision 0006_operations and its downgrade with data in the database, on SQLite and
PostgreSQL: upgraded from 0005, every job and study reads as before with the new columns NULL;
the new tables and columns take rows; downgraded, they go again and every other column of jobs
and studies is as it was; upgraded once more, the service works. (The release fixture's upgrade
through it: test_migration_queue.py.)"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from alembic import command
from fastapi.testclient import TestClient
from sqlalchemy import MetaData, inspect, select, text
from subprocesses import upgraded

from service import db
from service.app import create_app
from service.settings import ServiceSettings

BEFORE = "0005_studies"
BASE = {"mode": "online", "criterion": "success_rate", "generations": 1, "population": 4}
NEW_TABLES = {"workers", "tokens"}
NEW_COLUMNS = {"jobs": {"submitted_by"}, "studies": {"submitted_by"},
               "generations": {"seconds", "lanes"}}  # fmt: skip


def table(url: str, name: str) -> tuple[set[str], list[dict[str, Any]]]:
    """The columns of table ``name`` and its rows (in key order), as the database has them."""
    engine = db.make_engine(url)
    metadata = MetaData()
    metadata.reflect(engine)
    found = metadata.tables[name]
    key = found.c.seq if "seq" in found.c else next(iter(found.primary_key.columns))
    with engine.connect() as connection:
        rows = [dict(r._mapping) for r in connection.execute(select(found).order_by(key))]
    engine.dispose()
    return set(found.columns.keys()), rows


def columns_of(url: str) -> dict[str, set[str]]:
    engine = db.make_engine(url)
    found = {t: {c["name"] for c in inspect(engine).get_columns(t)}
             for t in inspect(engine).get_table_names()}  # fmt: skip
    engine.dispose()
    return found


def downgrade(url: str, revision: str) -> None:
    engine = db.make_engine(url)
    config = db.alembic_config()
    with db.writer(engine).connect() as connection, connection.begin():
        config.attributes["connection"] = connection
        command.downgrade(config, revision)
    assert db.current_revision(engine) == revision
    engine.dispose()


def fill_revision_0005(url: str) -> None:
    """A study with one job and a job of its own, as revision 0005 stores them (this code's
    service refuses a database at an older revision, so they are written with plain SQL)."""
    now = datetime.now(UTC).replace(tzinfo=None)
    engine = db.make_engine(url)
    metadata = MetaData()
    metadata.reflect(engine)
    jobs, studies = metadata.tables["jobs"], metadata.tables["studies"]
    evolutions = metadata.tables["evolutions"]
    job = {"kind": "evolution", "payload": BASE, "status": "queued", "priority": 0,
           "attempts": 0, "not_before": now, "cancel_requested": False, "created_at": now,
           "updated_at": now}  # fmt: skip
    with engine.begin() as connection:
        connection.execute(
            studies.insert().values(
                id="s" * 32,
                name="o",
                request={"base": BASE},
                replicate_over="seed",
                variants=1,
                lane_steps=10,
                max_job_lane_steps=10,
                created_at=now,
            )
        )
        connection.execute(
            jobs.insert().values(id="a" * 32, study_id="s" * 32, variant={}, variant_index=0, **job)
        )
        connection.execute(jobs.insert().values(id="b" * 32, **job))
        for job_id in ("a" * 32, "b" * 32):
            connection.execute(
                evolutions.insert().values(
                    job_id=job_id,
                    mode="online",
                    criterion="success_rate",
                    generations_total=1,
                    generations_done=0,
                )
            )
    engine.dispose()


def fill_new_parts(url: str) -> None:
    """A worker, a token and submitters in the new tables and columns."""
    now = datetime.now(UTC).replace(tzinfo=None)
    engine = db.make_engine(url)
    with engine.begin() as connection:
        connection.execute(
            text(
                "INSERT INTO workers (id, host, pid, version, concurrency, workers, ray_cpus,"
                " lease_seconds, started_at, heartbeat_at, jobs, jobs_finished, jobs_failed)"
                " VALUES ('w', 'h', 1, '0.1.0', 2, 'ray', 8, 60, :now, :now, '[]', 3, 1)"
            ),
            {"now": now},
        )
        connection.execute(
            text(
                "INSERT INTO tokens (name, role, token_hash, created_at)"
                " VALUES ('ada', 'submit', :hash, :now)"
            ),
            {"hash": "0" * 64, "now": now},
        )
        connection.execute(text("UPDATE jobs SET submitted_by = 'ada'"))
        connection.execute(text("UPDATE studies SET submitted_by = 'ada'"))
    engine.dispose()


def test_operations_revision_round_trip(database_url: str) -> None:
    url = upgraded(database_url, BEFORE)
    fill_revision_0005(url)
    before = {name: table(url, name) for name in ("jobs", "studies")}
    assert not NEW_TABLES & set(columns_of(url))

    upgraded(url)
    columns = columns_of(url)
    assert set(columns) >= NEW_TABLES
    for name, added in NEW_COLUMNS.items():
        assert added <= columns[name]
    for name in ("jobs", "studies"):
        _, rows = table(url, name)
        assert [r["submitted_by"] for r in rows] == [None] * len(rows)
        assert [{k: v for k, v in r.items() if k != "submitted_by"} for r in rows] == before[name][
            1
        ]
    fill_new_parts(url)

    downgrade(url, BEFORE)
    columns = columns_of(url)
    assert not NEW_TABLES & set(columns)
    for name, added in NEW_COLUMNS.items():
        assert not added & columns[name]
    for name in ("jobs", "studies"):
        assert table(url, name) == before[name]

    upgraded(url)
    with TestClient(create_app(ServiceSettings(database_url=url))) as client:
        assert client.get("/v1/jobs").json()["count"] == 2
        assert client.post("/v1/jobs", json=BASE).status_code == 201
