"""``slipevo evolve``: run the genetic algorithm of SPEC §5 here, locally or on Ray.

Every generation can be checkpointed (``--checkpoint``); ``--resume`` continues a checkpoint
with the settings stored in it (only ``--generations`` may change, to extend the run). The same
seed and settings give the same result whatever ``--workers`` is and after any resume. The
model's settings are options too (``--adapt``, the body and rules options, ``--settings FILE``:
see :mod:`clients.cli.model`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console

from clients.cli import options
from clients.cli.ga import NO_GA, GAOptions, ga_options
from clients.cli.model import (
    GA_KEYS,
    MODEL_KEYS,
    NO_MODEL_OPTIONS,
    ModelOptions,
    build_settings,
    command_line,
)
from clients.cli.model import model_options as with_model_options
from clients.cli.progress import GenerationProgress, figures_text
from clients.cli.scenario import NO_GRID_SCENARIO, GridScenario, grid_scenario_options
from worker.run import Workers
from worker.settings import EvolutionSettings

if TYPE_CHECKING:  # the run's modules are imported by the command (the options need none)
    from worker.results import BestRuleSet
    from worker.state import GAState

WorkersOption = Annotated[
    Workers,
    typer.Option(
        "--workers",
        case_sensitive=False,
        help="local: this process; ray: the cluster at RAY_ADDRESS, or a local one.",
    ),
]
RayCpusOption = Annotated[
    int | None, typer.Option("--ray-cpus", min=1, help="CPUs of a local Ray cluster.")
]
OutOption = Annotated[
    Path | None, typer.Option("--out", dir_okay=False, help="Write the best rule set as JSON.")
]
CheckpointOption = Annotated[
    Path | None,
    typer.Option("--checkpoint", dir_okay=False, help="Write the GA state after every generation."),
]
ResumeOption = Annotated[
    Path | None,
    typer.Option(
        "--resume",
        exists=True,
        dir_okay=False,
        help="Continue this checkpoint (its settings are used; it keeps being updated).",
    ),
]


@with_model_options(MODEL_KEYS + GA_KEYS)
@ga_options()
@grid_scenario_options()
def evolve(
    ctx: typer.Context,
    mode: options.Mode,
    ga: GAOptions = NO_GA,
    grid_scenario: GridScenario = NO_GRID_SCENARIO,
    workers: WorkersOption = Workers.LOCAL,
    ray_cpus: RayCpusOption = None,
    out: OutOption = None,
    checkpoint: CheckpointOption = None,
    resume: ResumeOption = None,
    model: ModelOptions = NO_MODEL_OPTIONS,
) -> None:
    """Evolve rule sets with the genetic algorithm and report the best one."""
    from worker.ga import evolve as run_ga
    from worker.run import best_record, evaluator_for
    from worker.state import save_checkpoint

    state: GAState | None = None
    if resume is not None:
        if model.any:
            raise typer.BadParameter(
                "continues the checkpoint's own settings (only --generations may change)",
                param_hint="'--resume'",
            )
        settings, state = _load(resume)
        if ga.values["generations"] is not None:
            settings = _replace_generations(settings, ga.values["generations"])
        checkpoint = checkpoint or resume
    else:
        given = command_line(ctx, **ga.command_values(), **grid_scenario.command_values())
        settings = build_settings({**model.merged(given), "mode": mode.value})
    report = _Report(settings)

    def on_generation(new: GAState) -> None:
        if checkpoint is not None:
            save_checkpoint(checkpoint, settings, new)
        report.generation(new)

    with evaluator_for(settings, workers, ray_cpus=ray_cpus) as evaluator, report:
        final = run_ga(settings, evaluator, state=state, on_generation=on_generation)
    record = best_record(settings, final)
    if out is not None:
        out.write_text(json.dumps(record.model_dump(mode="json"), indent=2) + "\n")
    report.summary(record)


def _load(path: Path) -> tuple[EvolutionSettings, GAState]:
    from worker.state import load_checkpoint

    try:
        return load_checkpoint(path)
    except (ValueError, KeyError, TypeError) as exc:
        raise typer.BadParameter(
            f"{path} is not a slipevo checkpoint: {exc}", param_hint="'--resume'"
        ) from None


def _replace_generations(settings: EvolutionSettings, generations: int) -> EvolutionSettings:
    data = settings.to_dict()
    data["generations"] = generations
    return EvolutionSettings.from_dict(data)


class _Report:
    """Progress per generation (see :mod:`clients.cli.progress`) and the final summary."""

    def __init__(self, settings: EvolutionSettings) -> None:
        self.settings = settings
        self.view = GenerationProgress()

    def __enter__(self) -> _Report:
        self.view.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self.view.__exit__(*exc)

    def generation(self, state: GAState) -> None:
        stats, best = state.history[-1], state.best
        assert best is not None
        figures = figures_text(
            best.success_rate, best.mean_recovery, stats.mean_success_rate, stats.mean_mean_recovery
        )
        self.view.show(state.generation, self.settings.generations, figures)

    def summary(self, record: BestRuleSet) -> None:
        out = Console(highlight=False)
        out.print(f"best rule set: {record.rendering}")
        out.print(
            f"genome {','.join(f'{g:g}' for g in record.genome)}  "
            f"success {record.success_rate:.2f}%  mean recovery {record.mean_recovery:.2f} "
            f"{record.recovery_unit}  (generation {record.generation})"
        )
        if self.settings.scenario.is_terrain_set:
            for terrain in record.terrains:
                out.print(
                    f"  step {terrain.step_height:g} m: success {terrain.success_rate:.2f}%  "
                    f"mean recovery {terrain.mean_recovery:.2f} {record.recovery_unit}"
                )


def register(app: typer.Typer) -> None:
    """Add ``evolve`` to the app."""
    app.command("evolve")(evolve)
