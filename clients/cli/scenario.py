"""Grid and scenario options on the command line, for the commands that take job options
(evaluate, evolve, submit, analyze): ``--angles``, ``--stiffness``, ``--t-max``, ``--dt``,
``--step-height``, ``--step-heights``, ``--step-time`` and ``--shortcut/--no-shortcut``.

They are derived from the declarations of :class:`sim.Grid` and :class:`sim.Scenario` (flag,
metavar from the unit, help with meaning, unit and bounds, default), as the body and rules
options are (:mod:`clients.cli.model`). :func:`grid_scenario_options` adds them to a command in
place of its ``grid_scenario: GridScenario`` parameter, which receives their values gathered::

    @grid_scenario_options(exclude=("step_heights",))
    def evaluate(ctx: typer.Context, grid_scenario: GridScenario = NO_GRID_SCENARIO) -> None:
        given = command_line(ctx, **grid_scenario.command_values())

With ``of_job=True`` (``analyze --job``) an option not given is None (the job's value, else
SPEC's, which its help names) instead of SPEC's default.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Annotated, Any

import typer

import sim
from clients.cli import options
from sim.settings import interval_text, settings_of

#: The parts of the start the options set: field → (dataclass, its defaults, help panel).
PARTS: dict[str, tuple[type, object, str]] = {
    "grid": (sim.Grid, options.DEFAULT_GRID, options.GRID_PANEL),
    "scenario": (sim.Scenario, options.DEFAULT_SCENARIO, options.SCENARIO_PANEL),
}
#: The metavar of a number option by its setting's unit.
METAVARS = {"s": "SECONDS", "m": "METRES"}
#: An axis on the command line: its fields, ``MIN:MAX:COUNT``.
AXIS_METAVAR = ":".join(f.name.upper() for f in dataclasses.fields(sim.Axis))
#: A terrain set on the command line.
HEIGHTS_METAVAR = "H1,H2,…"
#: An option listed beside the one it is exclusive with, not in declaration order.
BESIDE = {"step_heights": "step_height"}


@dataclass(frozen=True)
class GridScenario:
    """The grid and scenario options of one command line, by parameter name (with ``of_job``,
    None: not given)."""

    values: dict[str, Any] = field(default_factory=dict)
    of_job: bool = False

    def scenario(self) -> sim.Scenario:
        """The scenario of the options (SPEC's value for one the command does not take), or
        ``typer.BadParameter`` naming the bad option."""
        given = {
            name: self.values.get(name, getattr(options.DEFAULT_SCENARIO, name))
            for name, (_, setting) in settings_of(sim.Scenario).items()
            if setting.count is None  # the terrain set: only as given
        }
        return options.make_scenario(**given, step_heights=self.values.get("step_heights"))

    def command_values(self) -> dict[str, Any]:
        """The options as :func:`clients.cli.model.command_line` takes them: checked first (the
        scenario, unless ``of_job``: the service checks it with the job's), a terrain set as its
        list of heights."""
        if self.of_job:
            return dict(self.values)
        scenario = self.scenario()
        values = dict(self.values)
        if "step_heights" in values:
            values["step_heights"] = options.heights_of(scenario)
        return values


#: The ``grid_scenario`` default of a decorated command's own signature (the decorator passes
#: one).
NO_GRID_SCENARIO = GridScenario()


def grid_scenario_options(
    exclude: tuple[str, ...] = (), *, of_job: bool = False
) -> Callable[[Any], Any]:
    """Decorate a command that has a ``grid_scenario: GridScenario`` parameter: its command line
    gets one option per grid and scenario setting but ``exclude`` there instead."""

    def decorate(command: Callable[..., Any]) -> Callable[..., Any]:
        own = inspect.signature(command, eval_str=True)
        added = [p for p in option_parameters(of_job) if p.name not in exclude]
        names = [p.name for p in added]
        parameters: list[inspect.Parameter] = []
        for name, parameter in own.parameters.items():
            if name == "grid_scenario":  # the options stand in its place, of its kind
                parameters.extend(p.replace(kind=parameter.kind) for p in added)
            else:
                parameters.append(parameter)

        @functools.wraps(command)
        def wrapper(**kwargs: Any) -> Any:
            values = {name: kwargs.pop(name) for name in names}
            return command(**kwargs, grid_scenario=GridScenario(values, of_job))

        wrapper.__signature__ = own.replace(parameters=parameters)  # type: ignore[attr-defined]
        wrapper.__annotations__ = {p.name: p.annotation for p in parameters}
        del wrapper.__wrapped__  # typer reads the signature above
        return wrapper

    return decorate


def option_parameters(of_job: bool = False) -> list[inspect.Parameter]:
    """One keyword parameter per grid and scenario setting, in declaration order (but
    :data:`BESIDE`)."""
    found: dict[str, inspect.Parameter] = {}
    for cls, defaults, panel in PARTS.values():
        for name in settings_of(cls):
            annotation, default = _option(cls, name, getattr(defaults, name), panel, of_job)
            found[name] = inspect.Parameter(
                name, inspect.Parameter.KEYWORD_ONLY, default=default, annotation=annotation
            )
    order = [name for name in found if name not in BESIDE]
    for name, beside in BESIDE.items():
        order.insert(order.index(beside) + 1, name)
    return [found[name] for name in order]


def _option(cls: type, name: str, default: Any, panel: str, of_job: bool) -> tuple[Any, Any]:
    """(annotation, default) of the option of the setting ``name`` of ``cls``."""
    kind, setting = settings_of(cls)[name]
    flag = options.flag_of(name)
    declared: dict[str, Any] = {"rich_help_panel": panel}
    if kind is sim.Axis:
        shown = options.axis_text(default)
        declared.update(parser=options.parse_axis, metavar=AXIS_METAVAR)
        text = f"{shown}, or the job's"
        if not of_job:
            declared["show_default"] = shown
    elif setting.count is not None:  # several numbers, one comma-separated option
        count = interval_text(setting.count)
        tail = f"; {count} values (write {flag}=-1,0 when the first is negative)"
        help_text = options.help_of(cls, name, setting.request, tail=tail)
        option = typer.Option(flag, metavar=HEIGHTS_METAVAR, help=help_text, **declared)
        return Annotated[str | None, option], None
    elif kind is bool:
        flag, text = f"{flag}/--no-{flag[2:]}", f"{default}, or the job's"
    else:
        declared["metavar"] = METAVARS[setting.unit]
        text = f"{default:g}, or the job's"
    help_text = options.help_of(cls, name, tail=f" [{text}]" if of_job else "")
    option = typer.Option(flag, help=help_text, **declared)
    if of_job:
        return Annotated[kind | None, option], None
    return Annotated[kind, option], default
