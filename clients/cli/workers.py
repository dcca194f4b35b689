"""``slipevo workers``: the job workers the service's registry knows, as a table (``--json``:
as the API answers): every alive one and those gone within ``--gone-within`` seconds."""

from __future__ import annotations

from collections.abc import Callable
from datetime import datetime
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.table import Table

from clients.cli.remote import TokenOption, UrlOption, connect
from clients.defaults import DEFAULT_URL
from service.choices import GONE_WITHIN_SECONDS, Liveness

if TYPE_CHECKING:
    from service.schemas.workers import WorkerPublic, WorkersPublic


def _time(moment: datetime | None) -> str:
    return "" if moment is None else f"{moment:%Y-%m-%d %H:%M:%S}"


def _kind(worker: WorkerPublic) -> str:
    """``local``, or ``ray`` with its cluster's CPUs."""
    if worker.ray_cpus is None:
        return worker.workers
    return f"{worker.workers} ({worker.ray_cpus:g} CPUs)"


def _held(worker: WorkerPublic) -> str:
    """The jobs it holds of its concurrency, then their ids, one a line."""
    return "\n".join([f"{len(worker.jobs)}/{worker.concurrency}", *worker.jobs])


#: The table's columns, each its header and a worker's cell (the database's times, UTC).
COLUMNS: tuple[tuple[str, Callable[[WorkerPublic], str]], ...] = (
    ("id", lambda w: w.id),
    ("state", lambda w: str(w.state)),
    ("host", lambda w: w.host),
    ("pid", lambda w: str(w.pid)),
    ("version", lambda w: w.version),
    ("workers", _kind),
    ("jobs", _held),
    ("finished", lambda w: str(w.jobs_finished)),
    ("failed", lambda w: str(w.jobs_failed)),
    ("started", lambda w: _time(w.started_at)),
    ("last heard", lambda w: _time(w.heartbeat_at)),
    ("gone at", lambda w: _time(w.gone_at)),
)


def workers_table(page: WorkersPublic) -> Table:
    """One row per worker: its id, state, host, PID, version, kind, jobs held of its
    concurrency (and their ids), counts and times (the database's, UTC)."""
    alive = sum(w.state == Liveness.ALIVE for w in page.data)
    table = Table(
        title=f"workers: {alive} alive, {len(page.data) - alive} gone",
        caption="times: the database's clock, UTC",
    )
    for header, _ in COLUMNS:
        table.add_column(header, no_wrap=header in ("id", "state"))
    for worker in page.data:
        table.add_row(*(cell(worker) for _, cell in COLUMNS))
    return table


def workers(
    gone_within: Annotated[
        float,
        typer.Option(
            "--gone-within",
            min=0,
            help="List the workers gone within this many seconds too (the alive ones always).",
        ),
    ] = GONE_WITHIN_SECONDS,
    json_out: Annotated[bool, typer.Option("--json", help="Print the answer as JSON.")] = False,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
) -> None:
    """List the job workers: alive ones, and those gone lately (with when)."""
    with connect(url, token) as client:
        page = client.workers(gone_within=gone_within)
    if json_out:
        typer.echo(page.model_dump_json(indent=2))
        return
    Console(width=200).print(workers_table(page))


def register(app: typer.Typer) -> None:
    """Add ``workers`` to the app."""
    app.command("workers")(workers)
