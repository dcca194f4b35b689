"""``slipevo plot``: write a figure as PNG or SVG (the format follows ``-o``'s suffix).

- ``slipevo plot job ID fitness|stability_map``: a job's figure, from the service;
- ``slipevo plot analysis ID``: an analysis's figure, from the service;
- ``slipevo plot study ID curves|boxes``: a study's figure, from the service;
- ``slipevo plot file FILE``: drawn here from a file: a result of ``slipevo analyze -o``, or a
  checkpoint of ``slipevo evolve --checkpoint`` (its fitness curve).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from clients.cli.remote import JobIdArgument, TokenOption, UrlOption, connect
from clients.defaults import DEFAULT_URL
from service.choices import JobPlot, StudyPlot
from service.cli.errors import fail

plot_app = typer.Typer(
    name="plot", help="Write a figure (PNG or SVG) of a job, an analysis, a study or a file.",
    no_args_is_help=True,
)  # fmt: skip

OutOption = Annotated[
    Path | None,
    typer.Option("-o", "--out", dir_okay=False, help="The file (.png or .svg) [NAME.png]."),
]


def _target(out: Path | None, default: str) -> tuple[Path, str]:
    """The output path and its format (png or svg)."""
    path = out or Path(f"{default}.png")
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("png", "svg"):
        fail(f"Invalid value for '-o': {path} must end in .png or .svg")
    return path, fmt


def _save(path: Path, image: bytes) -> None:
    path.write_bytes(image)
    typer.echo(f"wrote {path}", err=True)


@plot_app.command("job")
def job_figure(
    job_id: JobIdArgument,
    name: Annotated[JobPlot, typer.Argument(case_sensitive=False, help="Which figure.")],
    out: OutOption = None,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
) -> None:
    """A job's fitness curve, or the stability map of its best rule set."""
    path, fmt = _target(out, f"{job_id}-{name.value}")
    with connect(url, token) as client:
        _save(path, client.job_plot(job_id, name.value, fmt))


@plot_app.command("analysis")
def analysis_figure(
    analysis_id: Annotated[str, typer.Argument(metavar="ID", help="The analysis's id.")],
    out: OutOption = None,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
) -> None:
    """The figure of a succeeded analysis."""
    path, fmt = _target(out, analysis_id)
    with connect(url, token) as client:
        _save(path, client.analysis_plot(analysis_id, fmt))


@plot_app.command("study")
def study_figure(
    study_id: Annotated[str, typer.Argument(metavar="ID", help="The study's id.")],
    name: Annotated[StudyPlot, typer.Argument(case_sensitive=False, help="Which figure.")],
    out: OutOption = None,
    url: UrlOption = DEFAULT_URL,
    token: TokenOption = None,
) -> None:
    """A study's figure of its finished runs: every run's best-so-far curve coloured by group
    (curves), or one box per group with its runs as points (boxes)."""
    path, fmt = _target(out, f"{study_id}-{name.value}")
    with connect(url, token) as client:
        _save(path, client.study_plot(study_id, name.value, fmt))


@plot_app.command("file")
def file_figure(
    source: Annotated[Path, typer.Argument(exists=True, dir_okay=False, metavar="FILE")],
    out: OutOption = None,
) -> None:
    """The figure of an analysis result or of a checkpoint's generations, drawn here."""
    from worker.analyses import analysis_result
    from worker.plots import analysis_plot, fitness_plot  # Matplotlib: only when drawing here
    from worker.results import GenerationStats

    path, fmt = _target(out, source.stem)
    try:
        data: Any = json.loads(source.read_text())
    except (OSError, ValueError) as exc:
        fail(f"Invalid value for 'FILE': {source} is not JSON ({exc})")
    try:
        if isinstance(data, dict) and "kind" in data:
            _save(path, analysis_plot(analysis_result(data), fmt))
            return
        if isinstance(data, dict) and "state" in data and "settings" in data:
            history = [GenerationStats.from_dict(g) for g in data["state"]["history"]]
            criterion = data["settings"]["criterion"]
            _save(path, fitness_plot(history, criterion=criterion, fmt=fmt))
            return
    except (ValueError, KeyError, TypeError) as exc:  # pydantic's ValidationError is a ValueError
        fail(f"Invalid value for 'FILE': {source} is not a valid result or checkpoint ({exc})")
    fail(f"Invalid value for 'FILE': {source} is neither an analysis result nor a checkpoint")


def register(app: typer.Typer) -> None:
    """Add ``plot`` (with its four sub-commands) to the app."""
    app.add_typer(plot_app)
