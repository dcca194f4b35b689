"""What the options of the commands that run the model (evaluate, evolve, ...) share: the
help of a setting from its declaration, ``--mode``, ``--json``, the command-line form of an axis
and of a terrain set, and the scenario of the scenario options, checked.

The grid and scenario options themselves are derived from their declarations in
:mod:`clients.cli.scenario`, the body and rules options in :mod:`clients.cli.model`. Bad values
become ``typer.BadParameter`` naming the option (one line, exit status 2, see
:mod:`service.cli.errors`).
"""

import math
from typing import Annotated

import typer
from typer._click.globals import get_current_context

import sim
from sim.settings import Interval, describe, interval_text, settings_of, within
from worker.settings import EvolutionSettings

DEFAULT_GRID = sim.Grid()
DEFAULT_SCENARIO = sim.Scenario()


def help_of(cls: type, name: str, bounds: Interval | None = None, tail: str = "") -> str:
    """The help of the setting ``name`` of the dataclass ``cls``: its meaning, unit and bounds
    (the model's, or ``bounds``), from its one declaration (:mod:`sim.settings`)."""
    text = describe(settings_of(cls)[name][1], bounds)
    return f"{text[:1].upper()}{text[1:]}{tail}."


def choice_help(cls: type, name: str, tail: str = "") -> str:
    """The help of the choice setting ``name`` of the dataclass ``cls``: its declared ``help``
    as written (it names the choices), else its meaning and the choices (``a, b or c``)."""
    kind, setting = settings_of(cls)[name]
    if setting.help:
        return f"{setting.help}{tail}."
    values = [member.value for member in kind]
    choices = f"{', '.join(values[:-1])} or {values[-1]}" if len(values) > 1 else values[0]
    return f"{setting.doc[:1].upper()}{setting.doc[1:]}: {choices}{tail}."


GRID_PANEL = "Start grid (SPEC §2)"
SCENARIO_PANEL = "Scenario (SPEC §1)"


def axis_text(axis: sim.Axis) -> str:
    """``MIN:MAX:COUNT``, the command-line form of an axis."""
    return f"{axis.min:g}:{axis.max:g}:{axis.count}"


def parse_axis(value: str | sim.Axis) -> sim.Axis:
    """Parse ``MIN:MAX:COUNT`` (an :class:`sim.Axis` default is passed through)."""
    if isinstance(value, sim.Axis):
        return value
    return sim.Axis.parse(value)


Mode = Annotated[
    sim.Mode,
    typer.Option(
        "--mode",
        help=choice_help(EvolutionSettings, "mode"),
        case_sensitive=False,
    ),
]


def parse_heights(text: str) -> tuple[float, ...]:
    """``0,-0.5,-1`` → step heights in metres (of ``--step-heights``)."""
    try:
        return tuple(float(h) for h in text.split(","))
    except ValueError:
        raise typer.BadParameter(
            f"expected comma-separated metres, got {text!r}", param_hint="'--step-heights'"
        ) from None


#: The terrain set's declaration: each height's request bounds, how many.
_TERRAIN_SET = settings_of(sim.Scenario)["step_heights"][1]


Json = Annotated[
    bool,
    typer.Option("--json", help="Print one JSON object per genome per line instead."),
]


def flag_of(name: str) -> str:
    """The option of a setting: ``step_time`` → ``--step-time``."""
    return f"--{name.replace('_', '-')}"


#: Scenario field → the option that sets it.
SCENARIO_OPTIONS = {name: flag_of(name) for name in settings_of(sim.Scenario)}


def heights_of(scenario: sim.Scenario) -> list[float] | None:
    """A scenario's terrain set as its JSON form, None for one terrain."""
    return None if scenario.step_heights is None else list(scenario.step_heights)


def make_scenario(
    t_max: float, dt: float, step_height: float, step_time: float, shortcut: bool,
    step_heights: str | None = None,
) -> sim.Scenario:  # fmt: skip
    """The scenario of the scenario options, or ``typer.BadParameter`` naming the bad one
    (``--step-height`` and ``--step-heights`` together: both)."""
    values = {"t_max": t_max, "dt": dt, "step_height": step_height, "step_time": step_time}
    for name, value in values.items():
        if not math.isfinite(value):
            raise typer.BadParameter(
                f"must be a finite number, got {value}", param_hint=f"'{SCENARIO_OPTIONS[name]}'"
            )
    heights = None if step_heights is None else parse_heights(step_heights)
    limits = _TERRAIN_SET.request
    if heights is not None and not all(math.isfinite(h) and within(h, limits) for h in heights):
        raise typer.BadParameter(
            f"each must be {interval_text(limits)} m, got {step_heights}",
            param_hint="'--step-heights'",
        )
    if heights is not None and step_height_given():
        raise typer.BadParameter(
            "give --step-height or --step-heights, not both",
            param_hint="'--step-height', '--step-heights'",
        )
    try:
        return sim.Scenario(**values, shortcut=shortcut, step_heights=heights)
    except ValueError as exc:
        message = str(exc)
        if message.startswith("Scenario.step_height and Scenario.step_heights"):
            raise typer.BadParameter(message) from None
        for name, option in SCENARIO_OPTIONS.items():
            prefix = f"Scenario.{name} "
            if message.startswith(prefix):
                raise typer.BadParameter(
                    message.removeprefix(prefix), param_hint=f"'{option}'"
                ) from None
        raise typer.BadParameter(message) from None


def step_height_given() -> bool:
    """Whether the command line of the running command gave ``--step-height`` itself."""
    context = get_current_context(silent=True)
    if context is None:
        return False
    source = context.get_parameter_source("step_height")
    return source is not None and source.name == "COMMANDLINE"
