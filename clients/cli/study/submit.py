"""``slipevo study submit``: create a study on the service — the base job of ``slipevo
submit``'s options, the fields ``--vary`` lists (their full factorial, the first slowest) and
``--replicates N`` seeds (the fastest axis).

``--vary-file FILE`` gives the request's ``vary`` as JSON instead, as ``POST /v1/studies``
takes it (an object, or a list of objects; the service checks it). Prints the study's id on
stdout (and how many jobs it queued on stderr); ``--wait`` then follows it as ``slipevo study
watch`` does. ``--mode`` may be left out when the study varies it (the base then takes the first
varied mode; every variant sets its own).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

import sim
from clients.cli.ga import NO_GA, GAOptions, ga_options
from clients.cli.model import (
    GA_KEYS,
    MODEL_KEYS,
    NO_MODEL_OPTIONS,
    ModelOptions,
    command_line,
    explicit,
)
from clients.cli.model import model_options as with_model_options
from clients.cli.options import choice_help
from clients.cli.remote import TokenOption, UrlOption, connect
from clients.cli.scenario import NO_GRID_SCENARIO, GridScenario, grid_scenario_options
from clients.cli.study.follow import PollOption, follow
from clients.cli.submit import JOB_PANEL
from clients.cli.vary import VARY_METAVAR, parse_vary
from clients.defaults import DEFAULT_URL, WAIT_SECONDS
from worker.settings import EvolutionSettings

STUDY_PANEL = "Study"
#: The path of the terrain set (exclusive with scenario.step_height in a job request).
STEP_HEIGHTS = "scenario.step_heights"

VaryOption = Annotated[
    list[str] | None,
    typer.Option(
        "--vary",
        metavar=VARY_METAVAR,
        show_default=False,
        help="Vary a job-request field over these values (repeatable; the study is the full "
        "factorial, the first --vary slowest). Values are JSON where they parse, else strings: "
        "--vary body.mass=70,80,90; --vary criterion=success_rate,recovery_time; a list in "
        "brackets (quote it): --vary 'scenario.step_heights=null,[0,-0.5,-1,-2.5]' (flat vs "
        "a terrain set).",
        rich_help_panel=STUDY_PANEL,
    ),
]
VaryFileOption = Annotated[
    Path | None,
    typer.Option(
        "--vary-file",
        dir_okay=False,
        metavar="FILE",
        help="The study's vary as JSON, as POST /v1/studies takes it, instead of --vary ('-' "
        "reads stdin): an object of path → values (or a list of such objects).",
        rich_help_panel=STUDY_PANEL,
    ),
]
ReplicatesOption = Annotated[
    int | None,
    typer.Option(
        "--replicates",
        min=1,
        help="Run every variant with this many consecutive seeds from --seed (the last, "
        "fastest axis); not with --vary seed=….",
        rich_help_panel=STUDY_PANEL,
    ),
]
ReplicateOverOption = Annotated[
    str | None,
    typer.Option(
        "--replicate-over",
        metavar="PATH",
        show_default=False,
        help="The varied field whose values are replicates of one group in the summary "
        "[default: seed].",
        rich_help_panel=STUDY_PANEL,
    ),
]
StudyNameOption = Annotated[
    str,
    typer.Option(
        "--name",
        help="The study's name (its jobs are named 'NAME #INDEX').",
        rich_help_panel=STUDY_PANEL,
    ),
]
ModeOption = Annotated[
    sim.Mode | None,
    typer.Option(
        "--mode",
        case_sensitive=False,
        show_default=False,
        help=choice_help(EvolutionSettings, "mode", "; may be left out with --vary mode=…"),
    ),
]


@with_model_options(MODEL_KEYS + GA_KEYS)
@ga_options()
@grid_scenario_options(exclude=("shortcut",))  # the service's choice (SPEC §6: exact)
def submit(
    ctx: typer.Context,
    name: StudyNameOption,
    mode: ModeOption = None,
    ga: GAOptions = NO_GA,
    grid_scenario: GridScenario = NO_GRID_SCENARIO,
    priority: Annotated[
        int,
        typer.Option(
            "--priority", help="Higher runs first (every job).", rich_help_panel=JOB_PANEL
        ),
    ] = 0,
    vary: VaryOption = None,
    vary_file: VaryFileOption = None,
    replicates: ReplicatesOption = None,
    replicate_over: ReplicateOverOption = None,
    idempotency_key: Annotated[
        str | None,
        typer.Option(
            "--idempotency-key",
            help="Submitting again with the same key returns the same study.",
            rich_help_panel=STUDY_PANEL,
        ),
    ] = None,
    wait: Annotated[
        bool, typer.Option("--wait", help="Follow the study until it finishes (as study watch).")
    ] = False,
    poll: PollOption = WAIT_SECONDS,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
    model: ModelOptions = NO_MODEL_OPTIONS,
) -> None:
    """Create a study: a job per variant of the base job's options; print its id."""
    varied = varied_of(vary or [], vary_file)
    given = command_line(ctx, **ga.command_values(), **grid_scenario.command_values())
    step_height_given = explicit(ctx, "step_height") or "step_height" in model.file.get(
        "scenario", {}
    )
    base = base_job(model.merged(given), mode, factorials(varied), step_height_given)
    request = study_request(
        name, {**base, "priority": priority}, varied, replicates, replicate_over
    )
    with connect(url, token) as client:
        study = client.submit_study(request, idempotency_key=idempotency_key)
        typer.echo(study.id)
        typer.echo(f"study {study.id} ({study.name}): {study.variants} jobs queued", err=True)
        if wait:
            follow(client, study.id, poll)


def varied_of(
    vary: list[str], vary_file: Path | None
) -> dict[str, list[Any]] | list[dict[str, Any]]:
    """The request's ``vary``: of the ``--vary`` options, or the ``--vary-file``'s JSON (an
    object or a list of objects, checked by the service); not both."""
    if vary_file is None:
        return parse_vary(vary)
    if vary:
        raise typer.BadParameter(
            "give --vary or --vary-file, not both", param_hint="'--vary', '--vary-file'"
        )
    from clients.cli.inputs import read_json

    data = read_json(vary_file, "'--vary-file'")
    if isinstance(data, dict) or (
        isinstance(data, list) and data and all(isinstance(item, dict) for item in data)
    ):
        return data
    raise typer.BadParameter(
        f"{vary_file}: expected a JSON object of path → values, or a non-empty list of them",
        param_hint="'--vary-file'",
    )


def factorials(varied: dict[str, list[Any]] | list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The factorials of a ``vary``: the object itself, or each of a list's."""
    return [varied] if isinstance(varied, dict) else varied


def base_job(
    settings: dict[str, Any],
    mode: sim.Mode | None,
    varied: list[dict[str, Any]],
    step_height_given: bool,
) -> dict[str, Any]:
    """The study's base job request: the options' settings and the mode (``--mode``, else the
    first mode of the first factorial, when every factorial varies it); ``typer.BadParameter``
    without either. A ``scenario.step_height`` that only its option's default put there (not
    ``step_height_given`` by the option or the file) is left out when the study varies the
    terrain set (the two are exclusive in a job request)."""
    if mode is None:
        if not varied or not all(isinstance(f.get("mode"), list) and f["mode"] for f in varied):
            raise typer.BadParameter(
                "give --mode, or vary it (--vary mode=offline,online)", param_hint="'--mode'"
            )
        base: dict[str, Any] = {"mode": varied[0]["mode"][0], **settings}
    else:
        base = {"mode": mode.value, **settings}
    scenario = base.get("scenario", {})
    terrain_varied = any(STEP_HEIGHTS in factorial for factorial in varied)
    if terrain_varied and not step_height_given and "step_heights" not in scenario:
        scenario.pop("step_height", None)
    return base


def study_request(
    name: str,
    base: dict[str, Any],
    vary: dict[str, list[Any]] | list[dict[str, Any]],
    replicates: int | None,
    replicate_over: str | None,
) -> dict[str, Any]:
    """The ``POST /v1/studies`` body (unset parts left out: the service's defaults)."""
    request: dict[str, Any] = {"name": name, "base": base, "vary": vary}
    if replicates is not None:
        request["replicates"] = replicates
    if replicate_over is not None:
        request["replicate_over"] = replicate_over
    return request


def register(app: typer.Typer) -> None:
    """Add ``study submit`` to the app."""
    app.command("submit")(submit)
