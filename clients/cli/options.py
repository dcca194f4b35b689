"""Options shared by the commands that run the model (evaluate, evolve, ...).

Each option is an ``Annotated`` type to use in a command's signature with the default given
here, so that every command spells, documents and validates it the same way::

    def evolve(
        mode: options.Mode,
        angles: options.Angles = options.DEFAULT_GRID.angles,
        stiffness: options.Stiffness = options.DEFAULT_GRID.stiffness,
        t_max: options.TMax = options.DEFAULT_SCENARIO.t_max,
        dt: options.Dt = options.DEFAULT_SCENARIO.dt,
        step_height: options.StepHeight = options.DEFAULT_SCENARIO.step_height,
        step_time: options.StepTime = options.DEFAULT_SCENARIO.step_time,
        shortcut: options.Shortcut = options.DEFAULT_SCENARIO.shortcut,
    ) -> None:
        grid = sim.Grid(angles=angles, stiffness=stiffness)
        scenario = options.make_scenario(t_max, dt, step_height, step_time, shortcut)

Bad values become ``typer.BadParameter`` naming the option (one line, exit status 2, see
:mod:`clients.cli.errors`).
"""

import math
from typing import Annotated

import typer
from typer._click.globals import get_current_context

import sim
from sim.settings import Interval, describe, interval_text, settings_of, within

DEFAULT_GRID = sim.Grid()
DEFAULT_SCENARIO = sim.Scenario()


def help_of(cls: type, name: str, bounds: Interval | None = None, tail: str = "") -> str:
    """The help of the setting ``name`` of the dataclass ``cls``: its meaning, unit and bounds
    (the model's, or ``bounds``), from its one declaration (:mod:`sim.settings`)."""
    text = describe(settings_of(cls)[name][1], bounds)
    return f"{text[:1].upper()}{text[1:]}{tail}."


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
        help="When the rules learn: offline (between episodes) or online (at every apex).",
        case_sensitive=False,
    ),
]
Angles = Annotated[
    sim.Axis,
    typer.Option(
        "--angles",
        parser=parse_axis,
        metavar="MIN:MAX:COUNT",
        show_default=axis_text(DEFAULT_GRID.angles),
        help=help_of(sim.Grid, "angles"),
        rich_help_panel=GRID_PANEL,
    ),
]
Stiffness = Annotated[
    sim.Axis,
    typer.Option(
        "--stiffness",
        parser=parse_axis,
        metavar="MIN:MAX:COUNT",
        show_default=axis_text(DEFAULT_GRID.stiffness),
        help=help_of(sim.Grid, "stiffness"),
        rich_help_panel=GRID_PANEL,
    ),
]
TMax = Annotated[
    float,
    typer.Option(
        "--t-max",
        metavar="SECONDS",
        help=help_of(sim.Scenario, "t_max"),
        rich_help_panel=SCENARIO_PANEL,
    ),
]
Dt = Annotated[
    float,
    typer.Option(
        "--dt",
        metavar="SECONDS",
        help=help_of(sim.Scenario, "dt"),
        rich_help_panel=SCENARIO_PANEL,
    ),
]
StepHeight = Annotated[
    float,
    typer.Option(
        "--step-height",
        metavar="METRES",
        help=help_of(sim.Scenario, "step_height"),
        rich_help_panel=SCENARIO_PANEL,
    ),
]
StepTime = Annotated[
    float,
    typer.Option(
        "--step-time",
        metavar="SECONDS",
        help=help_of(sim.Scenario, "step_time"),
        rich_help_panel=SCENARIO_PANEL,
    ),
]


def parse_heights(text: str) -> tuple[float, ...]:
    """``0,-0.5,-1`` → step heights in metres."""
    try:
        return tuple(float(h) for h in text.split(","))
    except ValueError:
        raise typer.BadParameter(
            f"expected comma-separated metres, got {text!r}", param_hint="'--step-heights'"
        ) from None


_TERRAIN_SET = settings_of(sim.Scenario)["step_heights"][1]
StepHeights = Annotated[
    str | None,
    typer.Option(
        "--step-heights",
        metavar="H1,H2,…",
        help=help_of(
            sim.Scenario,
            "step_heights",
            _TERRAIN_SET.request,
            tail=f"; {interval_text(_TERRAIN_SET.count or Interval())} values "
            "(write --step-heights=-1,0 when the first is negative)",
        ),
        rich_help_panel=SCENARIO_PANEL,
    ),
]
Shortcut = Annotated[
    bool,
    typer.Option(
        "--shortcut/--no-shortcut",
        help=help_of(sim.Scenario, "shortcut"),
        rich_help_panel=SCENARIO_PANEL,
    ),
]
Json = Annotated[
    bool,
    typer.Option("--json", help="Print one JSON object per genome per line instead."),
]


#: Scenario field → the option that sets it.
SCENARIO_OPTIONS = {
    "t_max": "--t-max",
    "dt": "--dt",
    "step_height": "--step-height",
    "step_time": "--step-time",
    "step_heights": "--step-heights",
}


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
