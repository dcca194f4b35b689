"""``slipevo submit``: queue a job on the service, with the job options of ``slipevo evolve``
(``--adapt``, the body and rules options and ``--settings FILE`` too; the service checks them).

Prints the new job's id on stdout; ``--wait`` then follows the job as ``slipevo watch`` does
(and exits 1 if it failed or was cancelled).
"""

from __future__ import annotations

from typing import Annotated, Any

import typer

from clients.cli import options
from clients.cli.ga import NO_GA, GAOptions, ga_options
from clients.cli.model import (
    GA_KEYS,
    MODEL_KEYS,
    NO_MODEL_OPTIONS,
    ModelOptions,
    command_line,
)
from clients.cli.model import model_options as with_model_options
from clients.cli.remote import TokenOption, UrlOption, connect
from clients.cli.scenario import NO_GRID_SCENARIO, GridScenario, grid_scenario_options
from clients.cli.watch import PollOption, follow
from clients.defaults import DEFAULT_URL, WAIT_SECONDS

JOB_PANEL = "Job"


@with_model_options(MODEL_KEYS + GA_KEYS)
@ga_options()
@grid_scenario_options(exclude=("shortcut",))  # the service's choice (SPEC §6: exact)
def submit(
    ctx: typer.Context,
    mode: options.Mode,
    ga: GAOptions = NO_GA,
    grid_scenario: GridScenario = NO_GRID_SCENARIO,
    priority: Annotated[
        int, typer.Option("--priority", help="Higher runs first.", rich_help_panel=JOB_PANEL)
    ] = 0,
    name: Annotated[
        str | None, typer.Option("--name", help="A label.", rich_help_panel=JOB_PANEL)
    ] = None,
    idempotency_key: Annotated[
        str | None,
        typer.Option(
            "--idempotency-key",
            help="Submitting again with the same key returns the same job.",
            rich_help_panel=JOB_PANEL,
        ),
    ] = None,
    wait: Annotated[
        bool, typer.Option("--wait", help="Follow the job until it finishes (as watch).")
    ] = False,
    poll: PollOption = WAIT_SECONDS,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
    model: ModelOptions = NO_MODEL_OPTIONS,
) -> None:
    """Queue a job that evolves rule sets on the service; print its id."""
    given = command_line(ctx, **ga.command_values(), **grid_scenario.command_values())
    settings = model.merged(given)
    body: dict[str, Any] = {"mode": mode, **settings, "priority": priority, "name": name}
    with connect(url, token) as client:
        job = client.submit(body, idempotency_key=idempotency_key)
        typer.echo(job.id)
        if wait:
            follow(client, job.id, poll)


def register(app: typer.Typer) -> None:
    """Add ``submit`` to the app."""
    app.command("submit")(submit)
