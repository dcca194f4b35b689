"""``slipevo analyze KIND``: one analysis of a rule set, here or on the service.

KIND is stability_map, step_sweep, ablation or trajectory (see ``worker.analyses``). The rule
set is ``--genome`` (ten genes, or 'baseline' for the non-adapting model) or ``--job ID`` (that
job's best rule set, on the service). Runs here (``--workers local`` or ``ray``) unless
``--submit`` (or ``--job``) sends it to the service, which queues it like a job; ``--wait``
then waits for its result. Mode, grid, scenario, ``--adapt``, the body and rules options and
``--settings FILE`` (:mod:`clients.cli.model`) default to the job's with ``--job``, else to
SPEC's; a body or rules given replaces the job's whole (its fields not given are SPEC's). The
result is written as JSON (``-o FILE``, else stdout), its figure with ``--plot FILE.png`` (or
.svg).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from pydantic import ValidationError

import sim
from clients.cli import options
from clients.cli.inputs import GenomeOption, parse_genome
from clients.cli.model import NO_MODEL_OPTIONS, ModelOptions, command_line
from clients.cli.model import model_options as with_model_options
from clients.cli.remote import TokenOption, UrlOption, connect
from clients.cli.scenario import NO_GRID_SCENARIO, GridScenario, grid_scenario_options
from clients.defaults import DEFAULT_URL
from worker.analyses import AnalysisKind
from worker.run import Workers

if TYPE_CHECKING:  # imported by the functions that use them (the options need none)
    from worker.analyses import AnalysisResult, AnalysisSpec

KIND_PANEL = "Options of the kind"


def parse_start(text: str) -> tuple[float, float]:
    """``ANGLE:STIFFNESS`` → (degrees, N/m)."""
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        return float(parts[0]), float(parts[1])
    except ValueError:
        raise typer.BadParameter(f"expected ANGLE:STIFFNESS, got {text!r}") from None


KindArgument = Annotated[
    AnalysisKind, typer.Argument(case_sensitive=False, help="What to compute.")
]
ModeOption = Annotated[
    sim.Mode | None,
    typer.Option("--mode", case_sensitive=False, help="offline or online [online, or the job's]."),
]
JobOption = Annotated[
    str | None, typer.Option("--job", metavar="ID", help="A job's best rule set (service).")
]
StepHeightsOption = Annotated[
    str | None,
    typer.Option(
        "--step-heights", metavar="H1,H2,…", help="step_sweep: metres.", rich_help_panel=KIND_PANEL
    ),
]
StartOption = Annotated[
    list[str] | None,
    typer.Option(
        "--start",
        metavar="ANGLE:STIFFNESS",
        help="trajectory: a start (repeat it for several).",
        rich_help_panel=KIND_PANEL,
    ),
]
WorkersOption = Annotated[
    Workers, typer.Option("--workers", case_sensitive=False, help="Where to run it here.")
]
OutOption = Annotated[
    Path | None, typer.Option("-o", "--out", dir_okay=False, help="Write the result (JSON) here.")
]
PlotOption = Annotated[
    Path | None, typer.Option("--plot", dir_okay=False, help="Write its figure (.png or .svg).")
]


@with_model_options()
@grid_scenario_options(exclude=("dt", "shortcut", "step_heights"), of_job=True)
def analyze(
    ctx: typer.Context,
    kind: KindArgument,
    mode: ModeOption = None,
    genome: GenomeOption = None,
    job: JobOption = None,
    grid_scenario: GridScenario = NO_GRID_SCENARIO,
    step_heights: StepHeightsOption = None,
    start: StartOption = None,
    workers: WorkersOption = Workers.LOCAL,
    submit: Annotated[bool, typer.Option("--submit", help="Queue it on the service.")] = False,
    wait: Annotated[bool, typer.Option("--wait", help="With --submit: wait for it.")] = False,
    out: OutOption = None,
    plot: PlotOption = None,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
    model: ModelOptions = NO_MODEL_OPTIONS,
) -> None:
    """Analyse a rule set: stability map, step sweep, ablation or trajectories."""
    if (genome is None) == (job is None):
        raise typer.BadParameter("give exactly one of --genome and --job", param_hint="'--genome'")
    if plot is not None and plot.suffix.lower() not in (".png", ".svg"):
        raise typer.BadParameter("must end in .png or .svg", param_hint="'--plot'")
    given = command_line(ctx, **grid_scenario.command_values())
    request = _request(kind, mode, genome, job, model.merged(given), step_heights, start)
    if job is not None or submit:
        result = _on_service(request, wait or out is not None or plot is not None, url, token)
    else:
        result = _here(request, workers)
    if result is None:
        return
    _write(result, out, plot)


def _request(
    kind: AnalysisKind, mode: sim.Mode | None, genome: str | None, job: str | None,
    settings: dict[str, Any], step_heights: str | None, start: list[str] | None,
) -> dict[str, Any]:  # fmt: skip
    """The ``POST /v1/analyses`` body of the options (only the options given) and the model's
    ``settings`` (:meth:`ModelOptions.merged`)."""
    body: dict[str, Any] = {**settings, "kind": kind, "mode": mode}
    if job is not None:
        body["job_id"] = job
    else:
        genes = parse_genome(genome or "")
        body.update(genome=None if genes is None else genes.tolist(), non_adapting=genes is None)
        body["mode"] = mode or sim.Mode.ONLINE
    if step_heights is not None:
        body["step_heights"] = list(options.parse_heights(step_heights))
    if start:
        body["starts"] = [list(parse_start(s)) for s in start]
    return {key: value for key, value in body.items() if value is not None}


def _here(request: dict[str, Any], workers: Workers) -> AnalysisResult:
    """Run the request here, after the checks and conversion the service makes."""
    from worker.analyses import run_analysis
    from worker.run import runner_for

    with runner_for(workers) as runner:
        return run_analysis(local_spec(request), runner)


def local_spec(request: dict[str, Any]) -> AnalysisSpec:
    """The spec of a ``POST /v1/analyses`` body without ``job_id``, as the service makes it
    (:meth:`AnalysisCreate.to_spec`), or ``typer.BadParameter`` naming the field and reason."""
    from service.schemas.analyses import AnalysisCreate

    try:
        return AnalysisCreate.model_validate(request).to_spec()
    except ValidationError as exc:
        error = exc.errors()[0]
        where = ".".join(str(part) for part in error["loc"]) or "request"
        raise typer.BadParameter(f"{where}: {error['msg']}") from None
    except ValueError as exc:
        raise typer.BadParameter(str(exc)) from None


def _on_service(
    request: dict[str, Any], wait: bool, url: str, token: str | None
) -> AnalysisResult | None:
    with connect(url, token) as client:
        analysis = client.submit_analysis(request)
        typer.echo(analysis.id, err=wait)
        if not wait:
            return None
        done = client.wait_analysis(analysis.id)
    if done.result is None:
        typer.echo(f"analysis {done.id} {done.status}: {done.error or ''}".strip(), err=True)
        raise typer.Exit(1)
    return done.result


def _write(result: AnalysisResult, out: Path | None, plot: Path | None) -> None:
    text = json.dumps(result.model_dump(mode="json"))
    if out is None and plot is None:
        typer.echo(text)
    if out is not None:
        out.write_text(text + "\n")
        typer.echo(f"wrote {out}", err=True)
    if plot is not None:
        from worker.plots import analysis_plot  # Matplotlib: only for a command that draws

        plot.write_bytes(analysis_plot(result, plot.suffix.lower().lstrip(".")))
        typer.echo(f"wrote {plot}", err=True)


def register(app: typer.Typer) -> None:
    """Add ``analyze`` to the app."""
    app.command("analyze")(analyze)
