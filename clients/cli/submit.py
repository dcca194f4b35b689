"""``slipevo submit``: queue a job on the service, with the job options of ``slipevo evolve``
(``--adapt``, the body and rules options and ``--settings FILE`` too; the service checks them).

Prints the new job's id on stdout; ``--wait`` then follows the job as ``slipevo watch`` does
(and exits 1 if it failed or was cancelled).
"""

from __future__ import annotations

from typing import Annotated, Any

import typer

from clients.cli import options
from clients.cli.evolve import (
    DEFAULTS,
    AggregateOption,
    CriterionOption,
    GenerationsOption,
    PopulationOption,
    SeedOption,
)
from clients.cli.model import (
    GA_KEYS,
    MODEL_KEYS,
    NO_MODEL_OPTIONS,
    ModelOptions,
    command_line,
)
from clients.cli.model import model_options as with_model_options
from clients.cli.remote import TokenOption, UrlOption, connect
from clients.cli.watch import PollOption, follow
from clients.client import DEFAULT_URL, WAIT_SECONDS

JOB_PANEL = "Job"


@with_model_options(MODEL_KEYS + GA_KEYS)
def submit(
    ctx: typer.Context,
    mode: options.Mode,
    criterion: CriterionOption = DEFAULTS.criterion,
    generations: GenerationsOption = None,
    population: PopulationOption = DEFAULTS.population,
    seed: SeedOption = DEFAULTS.seed,
    angles: options.Angles = options.DEFAULT_GRID.angles,
    stiffness: options.Stiffness = options.DEFAULT_GRID.stiffness,
    t_max: options.TMax = options.DEFAULT_SCENARIO.t_max,
    dt: options.Dt = options.DEFAULT_SCENARIO.dt,
    step_height: options.StepHeight = options.DEFAULT_SCENARIO.step_height,
    step_heights: options.StepHeights = None,
    step_time: options.StepTime = options.DEFAULT_SCENARIO.step_time,
    aggregate: AggregateOption = DEFAULTS.aggregate,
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
    scenario = options.make_scenario(t_max, dt, step_height, step_time, True, step_heights)
    given = command_line(
        ctx, criterion=criterion, population=population, seed=seed,
        generations=DEFAULTS.generations if generations is None else generations,
        angles=angles, stiffness=stiffness, t_max=t_max, dt=dt, step_height=step_height,
        step_heights=options.heights_of(scenario), step_time=step_time, aggregate=aggregate,
    )  # fmt: skip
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
