"""The schema check of the commands that use the service's database: ``serve`` and ``worker``
refuse, in one line naming ``slipevo db upgrade``, a database not at this slipevo's revision."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

from service.cli.errors import fail

if TYPE_CHECKING:
    from sqlalchemy import Engine

#: The command that brings a database to this slipevo's revision.
UPGRADE = "slipevo db upgrade"
#: Exit status of a command refused for its database (usage errors are 2).
REFUSED = 1


@contextmanager
def engine_for(url: str) -> Iterator[Engine]:
    """An engine on ``url``; a database that cannot be used ends the command in one line."""
    from sqlalchemy.exc import DBAPIError

    from service import db  # SQLAlchemy and Alembic: only for the commands that use a database

    engine = db.make_engine(url)
    try:
        yield engine
    except DBAPIError as exc:
        reason = str(exc.orig).strip().splitlines()[0] if str(exc.orig).strip() else repr(exc)
        fail(f"the database cannot be used: {reason}", REFUSED)
    finally:
        engine.dispose()


def require_schema(url: str, command: str) -> None:
    """End ``slipevo <command>`` with one line naming :data:`UPGRADE` unless the database at
    ``url`` is at this slipevo's revision."""
    from service import db

    with engine_for(url) as engine:
        try:
            db.check_schema(engine)
        except db.SchemaVersionError as exc:
            advice = f"run `{UPGRADE}` first" if exc.behind else "use a newer slipevo"
            fail(f"slipevo {command}: {exc}; {advice}", REFUSED)
