"""``slipevo db``: the database's schema version. ``db upgrade`` runs the Alembic migrations
(:mod:`service.migrations`) up to this slipevo's revision; ``db current`` prints the revision
the database is at. ``serve`` and ``worker`` never upgrade: they refuse to start on a database
that is not at this slipevo's revision (:func:`service.cli.schema.require_schema`).
"""

from __future__ import annotations

import typer

from service.cli.jobworker import DatabaseUrlOption, DataDirOption, service_settings
from service.cli.schema import UPGRADE, engine_for

app = typer.Typer(
    name="db", help="The database's schema: upgrade it, or show its revision.", no_args_is_help=True
)


@app.command("upgrade")
def upgrade(database_url: DatabaseUrlOption = None, data_dir: DataDirOption = None) -> None:
    """Upgrade the database's schema to this slipevo's revision (a new database gets its tables;
    an up-to-date one is left as it is). Safe to run while other upgrades run."""
    from service import db  # Alembic: only for the commands that use a database

    settings = service_settings(database_url=database_url, data_dir=data_dir)
    with engine_for(settings.url) as engine:
        before = db.current_revision(engine)
        db.upgrade(engine)
        after = db.current_revision(engine)
    was = "" if before == after else f" (was {before or 'none'})"
    typer.echo(f"database at revision {after}{was}")


@app.command("current")
def current(database_url: DatabaseUrlOption = None, data_dir: DataDirOption = None) -> None:
    """Print the revision the database's schema is at, and whether it is this slipevo's."""
    from service import db

    settings = service_settings(database_url=database_url, data_dir=data_dir)
    with engine_for(settings.url) as engine:
        revision = db.current_revision(engine)
        try:
            db.check_schema(engine)
            state = "up to date"
        except db.SchemaVersionError as exc:
            state = f"{exc}: run `{UPGRADE}`" if exc.behind else str(exc)
    typer.echo(f"{revision or 'none'} ({state})")


def register(main: typer.Typer) -> None:
    """Add ``db upgrade`` and ``db current`` to the app."""
    main.add_typer(app)
