"""``slipevo token``: people's API tokens, each working on the service's database directly
(``--database-url`` / ``SLIPEVO_DATABASE_URL``, as ``slipevo db``): whoever runs them can reach
the database, so they need no token themselves.

- ``token create NAME --role read|submit|admin [--max-active-jobs N] [--max-job-lane-steps X]``
  prints the new token once, alone on stdout (only its SHA-256 is kept);
- ``token list [--json]``: names, roles, created, last used (to the minute), revoked, quotas —
  never a token;
- ``token revoke NAME``: refused from the next request on; the name is never reused;
- ``token quota NAME [--max-active-jobs N|none] [--max-job-lane-steps X|none]``: a submit
  token's quotas (``none``: no quota of its own; an option not given: as it is).

The first token created closes an open service: from then on every API request needs a token
(``SLIPEVO_API_TOKEN`` or one of these), even once every token is revoked.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import datetime
from typing import TYPE_CHECKING, Annotated, Any

import typer

from service.choices import Role
from service.cli.errors import fail
from service.cli.jobworker import DatabaseUrlOption, DataDirOption, service_settings
from service.cli.schema import engine_for, require_schema

if TYPE_CHECKING:
    from service.store import Store, TokenRecord

app = typer.Typer(
    name="token",
    help="People's API tokens, in the service's database: create, list, revoke, set quotas.",
    no_args_is_help=True,
)

#: What ``token quota`` takes to clear a quota.
NONE = "none"

NameArgument = Annotated[str, typer.Argument(help="The token's name (its person's, say).")]
RoleOption = Annotated[
    Role,
    typer.Option(
        "--role",
        case_sensitive=False,
        help="read: read only; submit: also submit and cancel its own; admin: everything.",
    ),
]
ActiveJobsOption = Annotated[
    int | None,
    typer.Option(
        "--max-active-jobs", min=0, help="Most queued and running jobs (a submit token's)."
    ),
]
LaneStepsOption = Annotated[
    float | None,
    typer.Option(
        "--max-job-lane-steps",
        help="Largest work budget of one job, lane-steps (a submit token's; the service's "
        "SLIPEVO_MAX_LANE_STEPS still holds).",
    ),
]


@contextmanager
def opened(database_url: str | None, data_dir: Any, command: str) -> Iterator[Store]:
    """The store on the database the options name (refused in one line unless its schema is
    at this slipevo's revision)."""
    from service.store import Store  # SQLAlchemy: only for the commands that use a database

    settings = service_settings(database_url=database_url, data_dir=data_dir)
    require_schema(settings.url, f"token {command}")
    with engine_for(settings.url):  # a database error ends the command in one line
        store = Store.open(settings.url)
        try:
            yield store
        finally:
            store.close()


@app.command("create")
def create(
    name: NameArgument,
    role: RoleOption,
    max_active_jobs: ActiveJobsOption = None,
    max_job_lane_steps: LaneStepsOption = None,
    database_url: DatabaseUrlOption = None,
    data_dir: DataDirOption = None,
) -> None:
    """Create a token and print it, once (only its hash is kept). A name is 1 to 100 letters,
    digits and . _ @ -, never one used before (a revoked token's included); `api-token` is
    SLIPEVO_API_TOKEN's."""
    from service.store import TokenExistsError

    with opened(database_url, data_dir, "create") as store:
        try:
            record, token = store.create_token(
                name, role, max_active_jobs=max_active_jobs, max_job_lane_steps=max_job_lane_steps
            )
        except ValueError as exc:
            fail(str(exc))
        except TokenExistsError:
            fail(
                f"a token named {name!r} exists (revoked ones too): a name is never reused, so "
                "what it submitted stays one person's; choose another name"
            )
    typer.echo(token)
    typer.echo(
        f"token {record.name!r} ({record.role}) created: it is shown only this once", err=True
    )


@app.command("list")
def list_tokens(
    json_out: Annotated[bool, typer.Option("--json", help="Print them as JSON.")] = False,
    database_url: DatabaseUrlOption = None,
    data_dir: DataDirOption = None,
) -> None:
    """List every token (revoked ones too), oldest first: never a token itself."""
    with opened(database_url, data_dir, "list") as store:
        records = store.list_tokens()
    if json_out:
        typer.echo(json.dumps([token_json(r) for r in records], indent=2))
        return
    from rich.console import Console

    Console(width=160).print(tokens_table(records))


def token_json(record: TokenRecord) -> dict[str, Any]:
    """A token's listing as JSON (times ISO 8601, UTC; null: never, or no quota)."""

    def at(moment: datetime | None) -> str | None:
        return None if moment is None else moment.isoformat()

    return {
        "name": record.name,
        "role": str(record.role),
        "created_at": at(record.created_at),
        "last_used_at": at(record.last_used_at),
        "revoked_at": at(record.revoked_at),
        "max_active_jobs": record.max_active_jobs,
        "max_job_lane_steps": record.max_job_lane_steps,
    }


def tokens_table(records: list[TokenRecord]) -> Any:
    """One row per token: name, role, created, last used, revoked, quotas."""
    from rich.table import Table

    def at(moment: datetime | None) -> str:
        return "" if moment is None else f"{moment:%Y-%m-%d %H:%M} UTC"

    table = Table(title=f"{len(records)} tokens")
    columns = ("name", "role", "created", "last used", "revoked", "max active jobs")
    for column in (*columns, "max job lane-steps"):
        table.add_column(column)
    for r in records:
        steps = r.max_job_lane_steps
        table.add_row(
            r.name,
            str(r.role),
            at(r.created_at),
            at(r.last_used_at),
            at(r.revoked_at),
            "" if r.max_active_jobs is None else str(r.max_active_jobs),
            "" if steps is None else f"{steps:.3g}",
        )
    return table


@app.command("revoke")
def revoke(
    name: NameArgument, database_url: DatabaseUrlOption = None, data_dir: DataDirOption = None
) -> None:
    """Revoke a token: every request with it is refused from now on (401)."""
    from service.store import TokenNotFoundError

    with opened(database_url, data_dir, "revoke") as store:
        try:
            before = store.get_token(name)
            record = store.revoke_token(name)
        except TokenNotFoundError:
            fail(f"no token is named {name!r}")
    assert record.revoked_at is not None
    when = f"{record.revoked_at:%Y-%m-%d %H:%M:%S} UTC"
    was = "was already revoked" if before.revoked else "revoked"
    typer.echo(f"token {name!r} {was} at {when}")


def quota_value(text: str | None, kind: type[int] | type[float], option: str) -> Any:
    """A quota option's value: the KEEP marker when not given, None for ``none``, else a
    number (``int`` ≥ 0, or a finite ``float`` > 0); a bad one ends the command."""
    from service.store import KEEP

    if text is None:
        return KEEP
    if text.strip().lower() == NONE:
        return None
    try:
        value = kind(text)
    except ValueError:
        fail(f"{option}: {text!r} is not a number or {NONE}")
    if not math.isfinite(value) or value < 0 or (kind is float and value == 0):
        fail(f"{option}: {text!r} is out of range ({'0 or more' if kind is int else 'above 0'})")
    return value


@app.command("quota")
def quota(
    name: NameArgument,
    max_active_jobs: Annotated[
        str | None,
        typer.Option(
            "--max-active-jobs", help=f"Most queued and running jobs, or {NONE} (no quota)."
        ),
    ] = None,
    max_job_lane_steps: Annotated[
        str | None,
        typer.Option(
            "--max-job-lane-steps",
            help=f"Largest work budget of one job, lane-steps, or {NONE} (the service's).",
        ),
    ] = None,
    database_url: DatabaseUrlOption = None,
    data_dir: DataDirOption = None,
) -> None:
    """Set a submit token's quotas (an option not given stays as it is); they hold from its
    next submission on."""
    from service.store import TokenNotFoundError

    active = quota_value(max_active_jobs, int, "--max-active-jobs")
    steps = quota_value(max_job_lane_steps, float, "--max-job-lane-steps")
    with opened(database_url, data_dir, "quota") as store:
        try:
            record = store.set_token_quota(name, max_active_jobs=active, max_job_lane_steps=steps)
        except TokenNotFoundError:
            fail(f"no token is named {name!r}")
        except ValueError as exc:
            fail(str(exc))
    steps = record.max_job_lane_steps
    typer.echo(
        f"token {name!r}: max_active_jobs "
        f"{NONE if record.max_active_jobs is None else record.max_active_jobs}, "
        f"max_job_lane_steps {NONE if steps is None else f'{steps:.6g}'}"
    )


def register(main: typer.Typer) -> None:
    """Add ``token create``, ``list``, ``revoke`` and ``quota`` to the app."""
    main.add_typer(app)
