"""The genetic algorithm's options on the command line, for the commands that take a job's
settings (evolve, submit, study submit): one option per setting of
:class:`worker.settings.EvolutionSettings` that is neither the mode (``--mode``), a part of the
start (the grid and scenario options, :mod:`clients.cli.scenario`) nor of the model (``--adapt``,
the body and rules options, :mod:`clients.cli.model`) — today ``--criterion``,
``--generations``, ``--population``, ``--seed`` and ``--aggregate``, and any setting declared
there later.

Each option is derived from its setting's declaration (:mod:`sim.settings`): the flag from its
name, the type and default from the field, the help from its meaning (or its fuller ``help``),
unit and bounds. A number's bounds on the command line are the lower side of a request's (what
a run needs to mean something, e.g. at least one generation) and the model's upper side (a local
run is not held to the service's caps). :func:`ga_options` adds them to a command in place of its
``ga: GAOptions`` parameter, which receives their values gathered, each where its setting is
declared: those declared before the grid in front of the grid and scenario options, those after
the scenario behind them::

    @ga_options(unset=("generations",))
    @grid_scenario_options()
    def evolve(ctx: typer.Context, ga: GAOptions = NO_GA, grid_scenario: GridScenario = ...):
        given = command_line(ctx, **ga.command_values(), **grid_scenario.command_values())
"""

from __future__ import annotations

import enum
import functools
import inspect
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Annotated, Any

import typer

from clients.cli.model import ga_keys
from clients.cli.options import choice_help, help_of
from clients.cli.scenario import option_parameters
from sim.settings import Interval, settings_of
from worker.settings import EvolutionSettings

GA_PANEL = "Genetic algorithm (SPEC §5)"
#: The defaults of the GA options (the settings' own).
DEFAULTS = EvolutionSettings()
#: What the command line adds to a setting's help (the option it goes with).
NOTES = {"aggregate": " (with --step-heights)"}
#: The options that a command may leave unset (None: not given; the default is shown).
UNSET = ("generations",)


@dataclass(frozen=True)
class GAOptions:
    """The GA options of one command line, by setting name (None: an ``unset`` one not given)."""

    values: dict[str, Any] = field(default_factory=dict)
    defaults: object = DEFAULTS

    def command_values(self) -> dict[str, Any]:
        """The options as :func:`clients.cli.model.command_line` takes them: an option not given
        as its setting's default."""
        return {
            name: getattr(self.defaults, name) if value is None else value
            for name, value in self.values.items()
        }


#: The ``ga`` default of a decorated command's own signature (the decorator passes one).
NO_GA = GAOptions()


def ga_options(
    unset: tuple[str, ...] = UNSET, settings_class: type = EvolutionSettings
) -> Callable[[Any], Any]:
    """Decorate a command that has a ``ga: GAOptions`` parameter (and, after it, the grid and
    scenario options of :func:`clients.cli.scenario.grid_scenario_options`, applied first): its
    command line gets one option per GA setting of ``settings_class`` there instead, in
    declaration order (``unset`` ones default to None: not given)."""
    found = [option(name, name in unset, settings_class) for name in ga_keys(settings_class)]
    before, after = _split(found, settings_class)
    defaults = settings_class()

    def decorate(command: Callable[..., Any]) -> Callable[..., Any]:
        own = inspect.signature(command, eval_str=True)
        names = [p.name for p in (*before, *after)]
        kind = own.parameters["ga"].kind
        at = list(own.parameters).index("ga")
        kept = [p for name, p in own.parameters.items() if name != "ga"]
        start = {p.name for p in option_parameters()}  # the grid and scenario options
        behind = max((i + 1 for i, p in enumerate(kept) if p.name in start), default=at)
        placed = [p.replace(kind=kind) for p in before], [p.replace(kind=kind) for p in after]
        parameters = [*kept[:at], *placed[0], *kept[at:behind], *placed[1], *kept[behind:]]

        @functools.wraps(command)
        def wrapper(**kwargs: Any) -> Any:
            ga = GAOptions({name: kwargs.pop(name) for name in names}, defaults)
            return command(**kwargs, ga=ga)

        wrapper.__signature__ = own.replace(parameters=parameters)  # type: ignore[attr-defined]
        wrapper.__annotations__ = {p.name: p.annotation for p in parameters}
        del wrapper.__wrapped__  # typer reads the signature above
        return wrapper

    return decorate


def _split(
    found: list[inspect.Parameter], settings_class: type
) -> tuple[list[inspect.Parameter], list[inspect.Parameter]]:
    """The GA options declared before the grid, and those declared after it (behind the grid
    and scenario options)."""
    declared = list(settings_of(settings_class))
    first = declared.index("grid")
    before = [p for p in found if declared.index(p.name) < first]
    return before, [p for p in found if p not in before]


def option(
    name: str, unset: bool = False, settings_class: type = EvolutionSettings
) -> inspect.Parameter:
    """The keyword parameter of the option of the GA setting ``name`` of ``settings_class`` (see
    the module docstring); ``TypeError`` for a setting of a type the command line cannot take
    yet."""
    kind, setting = settings_of(settings_class)[name]
    default = getattr(settings_class(), name)
    flag = f"--{name.replace('_', '-')}"
    declared: dict[str, Any] = {"rich_help_panel": GA_PANEL}
    tail = NOTES.get(name, "")
    if isinstance(kind, type) and issubclass(kind, enum.Enum):
        declared["case_sensitive"] = False
        help_text = (
            choice_help(settings_class, name, tail)
            if setting.help
            else help_of(settings_class, name, tail=tail)
        )
    elif kind is bool:
        flag = f"{flag}/--no-{flag[2:]}"
        help_text = help_of(settings_class, name, tail=tail)
    elif kind in (int, float):
        request, model = setting.request, setting.bounds
        bounds = Interval(gt=request.gt, ge=request.ge, lt=model.lt, le=model.le)
        step = 1 if kind is int else 0
        low = bounds.ge if bounds.ge is not None else _moved(bounds.gt, step)
        high = bounds.le if bounds.le is not None else _moved(bounds.lt, -step)
        declared.update({k: v for k, v in (("min", low), ("max", high)) if v is not None})
        help_text = help_of(settings_class, name, bounds, tail=tail)
    else:
        where = f"{settings_class.__name__}.{name}"
        raise TypeError(f"no command-line option for {where} of type {kind!r}")
    annotation: Any = kind
    if unset:
        declared["show_default"] = _shown(default)
        annotation, default = kind | None, None
    typed = Annotated[annotation, typer.Option(flag, help=help_text, **declared)]
    return inspect.Parameter(
        name, inspect.Parameter.KEYWORD_ONLY, default=default, annotation=typed
    )


#: The criterion's option, for a command that ranks by it (``slipevo genomes``).
CriterionOption = option("criterion").annotation


def _moved(value: Any, step: int) -> Any:
    """An open bound as the nearest closed one of an integer (``> 0`` → ``min=1``)."""
    return None if value is None else value + step


def _shown(value: Any) -> str:
    return str(value.value if isinstance(value, enum.Enum) else value)


__all__ = ["DEFAULTS", "GA_PANEL", "NO_GA", "CriterionOption", "GAOptions", "ga_options", "option"]
