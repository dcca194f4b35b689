"""Revision 0005_studies and its downgrade with studies in the database: downgraded, the
studies and the columns go and their jobs stay as ordinary jobs (every other column as it was);
upgraded again, the jobs belong to no study and a new study can be made. On SQLite and
PostgreSQL. (The release fixture's upgrade through it: test_migration_queue.py.)"""

from __future__ import annotations

from typing import Any

from alembic import command
from fastapi.testclient import TestClient
from sqlalchemy import MetaData, inspect, select
from subprocesses import upgraded

from service import db
from service.app import create_app
from service.settings import ServiceSettings

BEFORE = "0004_generic_queue"
BASE = {"mode": "online", "criterion": "success_rate", "generations": 1, "population": 4}


def jobs_table(url: str) -> tuple[set[str], list[dict[str, Any]]]:
    """The columns of ``jobs`` and its rows (by seq), as the database has them."""
    engine = db.make_engine(url)
    metadata = MetaData()
    metadata.reflect(engine)
    table = metadata.tables["jobs"]
    with engine.connect() as connection:
        found = [dict(r._mapping) for r in connection.execute(select(table).order_by(table.c.seq))]
    engine.dispose()
    return set(table.columns.keys()), found


def test_a_downgrade_keeps_a_studys_jobs_as_jobs(database_url: str) -> None:
    url = upgraded(database_url)
    with TestClient(create_app(ServiceSettings(database_url=url))) as client:
        study = client.post("/v1/studies", json={"name": "d", "base": BASE, "replicates": 2})
        assert study.status_code == 201
        client.post("/v1/jobs", json=BASE)
    columns, before = jobs_table(url)
    assert {"study_id", "variant", "variant_index"} <= columns
    assert [r["variant_index"] for r in before] == [0, 1, None]

    engine = db.make_engine(url)
    config = db.alembic_config()
    with db.writer(engine).connect() as connection, connection.begin():
        config.attributes["connection"] = connection
        command.downgrade(config, BEFORE)
    assert db.current_revision(engine) == BEFORE
    assert "studies" not in inspect(engine).get_table_names()
    engine.dispose()
    columns, after = jobs_table(url)
    added = {"study_id", "variant", "variant_index", "submitted_by"}  # 0006's goes on the way
    assert not added & columns
    assert after == [{k: v for k, v in row.items() if k not in added} for row in before]

    upgraded(url)
    with TestClient(create_app(ServiceSettings(database_url=url))) as client:
        jobs = client.get("/v1/jobs").json()["data"]
        assert len(jobs) == 3 and all(j["study_id"] is None for j in jobs)
        again = client.post("/v1/studies", json={"name": "d", "base": BASE, "replicates": 2})
        assert again.status_code == 201
        assert client.get("/v1/jobs", params={"study": again.json()["id"]}).json()["count"] == 2
