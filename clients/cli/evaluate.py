"""``slipevo evaluate``: one or more rule sets (or the non-adapting model) over the start grid."""

import json
import time
from contextlib import nullcontext

import typer
from rich.console import Console
from rich.text import Text

import sim
from clients.cli import options
from clients.cli.inputs import GenomeOption, GenomesFileOption, genomes_from_options
from clients.cli.model import NO_MODEL_OPTIONS, ModelOptions, build_settings, command_line
from clients.cli.model import model_options as with_model_options
from clients.cli.scenario import NO_GRID_SCENARIO, GridScenario, grid_scenario_options


@with_model_options()
@grid_scenario_options(exclude=("step_heights",))
def evaluate(
    ctx: typer.Context,
    mode: options.Mode,
    genome: GenomeOption = None,
    genomes_file: GenomesFileOption = None,
    grid_scenario: GridScenario = NO_GRID_SCENARIO,
    json_lines: options.Json = False,
    model: ModelOptions = NO_MODEL_OPTIONS,
) -> None:
    """Evaluate rule sets over the start grid: success rate, mean recovery, stability map.

    Give one genome with --genome (or 'baseline', the non-adapting model) or several in a
    JSON file with --genomes-file; the model's settings with the options below or in a file
    (--settings). Without --json each genome gets a header and a map of the grid: a row per
    start angle, a column per start stiffness, successful starts shaded by their recovery,
    failed starts grey.
    """
    from clients.cli import render, summary  # NumPy: only for a command that evaluates

    genomes = genomes_from_options(genome, genomes_file)
    given = command_line(ctx, **grid_scenario.command_values())  # names a bad option
    settings = build_settings({**model.merged(given), "mode": mode.value})
    grid = settings.grid
    console = Console(highlight=False)
    status = Console(stderr=True)
    waiting = status.status(f"evaluating {grid.size:,} starts …") if status.is_terminal else None
    start = time.perf_counter()
    with waiting or nullcontext():
        evaluation = sim.evaluate(
            genomes,
            mode,
            grid=grid,
            scenario=settings.scenario,
            adapt=settings.adapt,
            body=settings.body,
            rules=settings.rules,
        )
    elapsed = time.perf_counter() - start
    records = summary.records(evaluation)
    if json_lines:
        for record in records:
            typer.echo(json.dumps(record))
        return
    width = render.cell_width_for(console.width, grid)
    for i, record in enumerate(records):
        if i:
            console.print()
        print_header(console, record)
        success, recovery = evaluation.success[i], evaluation.recovery[i]
        console.print(
            render.stability_map(success, recovery, grid, cell_width=width), soft_wrap=True
        )
        unit = record["recovery_unit"]
        console.print(render.legend(success, recovery, unit, width=console.width), soft_wrap=True)
    console.print(
        Text(f"{len(records)} × {grid.size:,} starts evaluated in {elapsed:.2f} s", style="dim")
    )


def print_header(console: Console, record: dict[str, object]) -> None:
    """Two lines: the rule set, then mode, success rate and mean recovery."""
    if record["genome"] is None:
        console.print(Text(str(record["rendering"]), style="bold"))
    else:
        console.print(Text(str(record["rendering"]), style="bold"), soft_wrap=True)
    line = Text(f"{record['mode']}  ·  success ")
    line.append(f"{record['success_rate']:.2f}%", style="bold")
    line.append(f" ({record['successes']:,} of {record['starts']:,} starts)  ·  mean recovery ")
    line.append(f"{record['mean_recovery']:.2f} {record['recovery_unit']}", style="bold")
    console.print(line)


def register(app: typer.Typer) -> None:
    """Add ``evaluate`` to the app."""
    app.command("evaluate")(evaluate)
