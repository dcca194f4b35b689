"""Engines, SQLite connection pragmas and the schema's version: explicit Alembic upgrades.

SQLite: every connection gets WAL mode, a busy timeout and foreign keys; the pysqlite driver's
own transaction handling is switched off so that SQLAlchemy's ``begin`` emits ``BEGIN`` for
readers and ``BEGIN IMMEDIATE`` for writers (engines from :func:`writer`), so that a write
transaction never fails half-way on a lock upgrade. The file's folder is created when missing.

The schema is upgraded only on request (:func:`upgrade`, ``slipevo db upgrade``); opening a
store checks that the database is at this code's revision (:func:`check_schema`).

Alembic is imported by the functions that use it: its package loads all of itself on any
import (about a quarter of the API's import time), and a process that only builds the app, or
opens no store, never needs it.
"""

from __future__ import annotations

import sqlite3
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sqlalchemy import Engine, create_engine, event, make_url, text
from sqlalchemy.engine import Connection
from sqlalchemy.pool import NullPool

if TYPE_CHECKING:
    from alembic.config import Config

#: Execution option that marks a write transaction (``BEGIN IMMEDIATE`` on SQLite).
WRITE_OPTION = "slipevo_write"
#: Execution option of statements run without a transaction on SQLite (no ``BEGIN``).
PEEK_OPTION = "slipevo_peek"
BUSY_TIMEOUT_MS = 30_000
#: Connections an engine keeps open, and how many more it opens while they are all busy.
POOL_SIZE = 10
POOL_OVERFLOW = 30
#: PostgreSQL advisory lock key that serialises concurrent upgrades.
MIGRATION_LOCK = 0x5117E70


class SchemaVersionError(Exception):
    """The database's schema is not at this code's revision (behind it, or unknown to it)."""

    def __init__(self, message: str, *, behind: bool) -> None:
        super().__init__(message)
        #: True when an upgrade would bring the database to this code's revision.
        self.behind = behind


def make_engine(url: str) -> Engine:
    """An engine for ``url``; SQLite files get their folder, pragmas and explicit BEGINs.

    Connections are pooled (:data:`POOL_SIZE` kept open, as many more while busy), on SQLite
    too: opening one and running its pragmas cost more than most of the service's queries.
    """
    parsed = make_url(url)
    pool: dict[str, Any] = {"pool_size": POOL_SIZE, "max_overflow": POOL_OVERFLOW}
    if parsed.get_backend_name() != "sqlite":
        return create_engine(url, pool_pre_ping=True, **pool)
    if parsed.database and parsed.database != ":memory:":
        Path(parsed.database).parent.mkdir(parents=True, exist_ok=True)
    else:
        pool = {"poolclass": NullPool}
    engine = create_engine(url, connect_args={"check_same_thread": False}, **pool)
    event.listen(engine, "connect", _sqlite_connect)
    event.listen(engine, "begin", _sqlite_begin)
    return engine


def writer(engine: Engine) -> Engine:
    """The same engine whose transactions are write transactions."""
    return engine.execution_options(**{WRITE_OPTION: True})


def peeker(engine: Engine) -> Engine:
    """An engine for the single-statement reads that pollers repeat: no transaction (a statement
    is consistent by itself), and on PostgreSQL a pool of its own without the ping before each
    checkout (a round trip as long as the read): a read on a connection the server dropped is
    retried once by the caller (SQLAlchemy then renews the whole pool)."""
    if is_sqlite(engine):  # the driver's autocommit is on (see _sqlite_connect): emit no BEGIN
        return engine.execution_options(**{PEEK_OPTION: True})
    return create_engine(
        engine.url,
        isolation_level="AUTOCOMMIT",
        pool_size=POOL_SIZE,
        max_overflow=POOL_OVERFLOW,
    )


def is_sqlite(engine: Engine) -> bool:
    return engine.dialect.name == "sqlite"


def _sqlite_connect(dbapi_connection: Any, _record: Any) -> None:
    dbapi_connection.isolation_level = None  # SQLAlchemy emits BEGIN itself (below)
    cursor = dbapi_connection.cursor()
    cursor.execute(f"PRAGMA busy_timeout={BUSY_TIMEOUT_MS}")
    _enable_wal(cursor)
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.execute("PRAGMA synchronous=FULL")  # a commit survives a power loss too
    cursor.close()


def _enable_wal(cursor: Any) -> None:
    """``PRAGMA journal_mode=WAL``, retried for up to the busy timeout. The mode is kept in the
    file, so only the first connections to a new file switch it; while another one holds a lock
    on that file (two ``slipevo db upgrade`` at once, or a service checking the version of a
    file being upgraded), SQLite refuses the switch with 'database is locked' at once, without
    waiting in its busy handler."""
    deadline = time.monotonic() + BUSY_TIMEOUT_MS / 1000
    while True:
        try:
            cursor.execute("PRAGMA journal_mode=WAL")
            return
        except sqlite3.OperationalError as exc:
            if "locked" not in str(exc) or time.monotonic() > deadline:
                raise
            time.sleep(0.01)


def _sqlite_begin(connection: Connection) -> None:
    options = connection.get_execution_options()
    if options.get(PEEK_OPTION, False):
        return
    connection.exec_driver_sql("BEGIN IMMEDIATE" if options.get(WRITE_OPTION, False) else "BEGIN")


def alembic_config() -> Config:
    """The Alembic configuration of the migrations shipped in :mod:`service.migrations`."""
    from alembic.config import Config

    config = Config()
    config.set_main_option("script_location", str(Path(__file__).with_name("migrations")))
    return config


def head_revision() -> str:
    """The revision this code's schema is at (the newest migration)."""
    from alembic.script import ScriptDirectory

    head = ScriptDirectory.from_config(alembic_config()).get_current_head()
    assert head is not None
    return head


def current_revision(engine: Engine) -> str | None:
    """The revision of the database's schema (None: no slipevo tables yet)."""
    from alembic.migration import MigrationContext

    with engine.connect() as connection:
        return MigrationContext.configure(connection).get_current_revision()


def check_schema(engine: Engine) -> None:
    """Raise :class:`SchemaVersionError` unless the database is at :func:`head_revision`."""
    from alembic.script import ScriptDirectory
    from alembic.util import CommandError

    current, head = current_revision(engine), head_revision()
    if current == head:
        return
    if current is None:
        raise SchemaVersionError(
            f"the database has no tables yet, this slipevo needs revision {head}", behind=True
        )
    try:
        ScriptDirectory.from_config(alembic_config()).get_revision(current)
    except CommandError:
        raise SchemaVersionError(
            f"the database is at revision {current}, unknown to this slipevo (at {head}): "
            "a newer slipevo wrote it",
            behind=False,
        ) from None
    raise SchemaVersionError(
        f"the database is at revision {current}, behind this slipevo's {head}", behind=True
    )


def upgrade(engine: Engine, revision: str = "head") -> None:
    """``alembic upgrade`` on ``engine`` (to the newest revision by default), serialised
    against concurrent upgrades on PostgreSQL by an advisory lock (SQLite: by its write lock)."""
    from alembic import command

    config = alembic_config()
    with writer(engine).connect() as connection, connection.begin():
        if engine.dialect.name == "postgresql":
            connection.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": MIGRATION_LOCK})
        config.attributes["connection"] = connection
        command.upgrade(config, revision)
