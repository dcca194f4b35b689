"""Database set-up: SQLite pragmas, migrations that match the models and run concurrently, a
store that refuses a database not at this code's revision (opening never upgrades), the status
enum enforced by the database itself, and the settings' environment variables."""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path

import pytest
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect, text
from sqlalchemy.exc import IntegrityError

from service import db
from service.models import Base
from service.settings import ServiceSettings
from service.store import Store
from worker.settings import EvolutionSettings

TABLES = {"jobs", "attempts", "generations", "checkpoints", "genomes", "idempotency_keys"}


def test_sqlite_connections_get_wal_and_a_busy_timeout(tmp_path: Path) -> None:
    engine = db.make_engine(f"sqlite:///{tmp_path / 'new' / 'folder' / 'x.db'}")
    with engine.connect() as connection:
        assert connection.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert connection.exec_driver_sql("PRAGMA busy_timeout").scalar() == db.BUSY_TIMEOUT_MS
        assert connection.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
        assert connection.exec_driver_sql("PRAGMA synchronous").scalar() == 2  # FULL
    assert (tmp_path / "new" / "folder" / "x.db").exists()


def test_migrations_create_exactly_the_models(database_url: str) -> None:
    engine = db.make_engine(database_url)
    db.upgrade(engine)
    db.upgrade(engine)  # a second upgrade changes nothing
    with engine.connect() as connection:
        context = MigrationContext.configure(connection)
        assert context.get_current_revision() is not None
        assert compare_metadata(context, Base.metadata) == []
        assert set(inspect(connection).get_table_names()) >= TABLES
    engine.dispose()


def test_concurrent_upgrades_of_a_new_database(database_url: str) -> None:
    errors: list[BaseException] = []
    start = threading.Barrier(3)

    def migrate() -> None:
        engine = db.make_engine(database_url)
        try:
            start.wait()
            db.upgrade(engine)
        except BaseException as exc:
            errors.append(exc)
        finally:
            engine.dispose()

    threads = [threading.Thread(target=migrate, daemon=True) for _ in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(60)
    assert not any(thread.is_alive() for thread in threads), "the migrations are stuck"
    assert errors == []  # db.upgrade serialises them: every one succeeds, none fails
    engine = db.make_engine(database_url)
    try:
        db.check_schema(engine)  # what the service and its workers demand before they start
        with engine.connect() as connection:
            versions = connection.execute(text("SELECT version_num FROM alembic_version")).all()
            assert [row[0] for row in versions] == [db.head_revision()]  # one schema, at head
            assert compare_metadata(MigrationContext.configure(connection), Base.metadata) == []
            assert set(inspect(connection).get_table_names()) >= TABLES
    finally:
        engine.dispose()


def test_the_database_refuses_an_unknown_status(
    store: Store, small_settings: Callable[..., EvolutionSettings]
) -> None:
    job, _ = store.create_job(small_settings())
    with pytest.raises(IntegrityError), store.engine.begin() as connection:
        connection.execute(text("UPDATE jobs SET status = 'paused' WHERE id = :id"), {"id": job.id})
    assert store.get_job(job.id).status == "queued"


def test_settings_come_from_slipevo_variables(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    default = ServiceSettings()
    assert default.url == f"sqlite:///{tmp_path / 'data' / 'slipevo.db'}"
    assert default.api_token is None and default.heartbeat_interval == default.lease_seconds / 3
    monkeypatch.setenv("SLIPEVO_DATABASE_URL", "postgresql+psycopg://u@h/d")
    monkeypatch.setenv("SLIPEVO_API_TOKEN", "t0k")
    monkeypatch.setenv("SLIPEVO_LEASE_SECONDS", "12")
    monkeypatch.setenv("SLIPEVO_MAX_ATTEMPTS", "5")
    monkeypatch.setenv("SLIPEVO_WORKERS", "local")
    settings = ServiceSettings()
    assert settings.url == "postgresql+psycopg://u@h/d"
    assert settings.api_token is not None and settings.api_token.get_secret_value() == "t0k"
    assert (settings.lease_seconds, settings.heartbeat_interval) == (12, 4)
    assert (settings.max_attempts, settings.workers) == (5, "local")
    monkeypatch.setenv("SLIPEVO_MAX_ATTEMPTS", "0")
    with pytest.raises(ValueError, match="max_attempts"):
        ServiceSettings()


def test_opening_a_store_never_upgrades_and_refuses_another_revision(database_url: str) -> None:
    engine = db.make_engine(database_url)
    with pytest.raises(db.SchemaVersionError, match="no tables yet") as empty:
        Store.open(database_url)
    assert empty.value.behind and db.current_revision(engine) is None  # nothing was created
    db.upgrade(engine, "0001")
    with pytest.raises(db.SchemaVersionError, match="at revision 0001, behind") as behind:
        Store.open(database_url)
    assert behind.value.behind
    db.upgrade(engine)
    assert db.current_revision(engine) == db.head_revision()
    Store.open(database_url).close()
    with engine.begin() as connection:
        connection.execute(text("UPDATE alembic_version SET version_num = 'f00d'"))
    with pytest.raises(db.SchemaVersionError, match="f00d, unknown to this slipevo") as ahead:
        Store.open(database_url)
    assert not ahead.value.behind
    engine.dispose()
