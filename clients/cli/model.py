"""Model settings on the command line: ``--adapt``, one option per body and rules setting and
``--settings FILE``, for the commands that run the model (evaluate, evolve, submit, analyze).

The body and rules options are derived from the declarations of :class:`sim.Body` and
:class:`sim.Rules` (flag, help with meaning, unit and bounds, default): ``--mass``,
``--leg-length``, …, ``--threshold``, ``--max-episodes``. :func:`model_options` adds them to a
command, which receives them gathered in one :class:`ModelOptions` argument named ``model``.

``--settings FILE`` is a JSON object of the shape of a job request's settings (and of the
``settings`` of a checkpoint or a best rule set): ``grid``, ``scenario``, ``adapt``, ``body``,
``rules`` and, for evolve and submit, the GA's settings (:data:`GA_KEYS`: ``criterion``,
``generations``, …; the mode is always ``--mode``). Each part is optional (SPEC's, or the
job's, where it is not given); an option given on the command line overrides the file's value
(:meth:`ModelOptions.merged`). A bad file is one line naming the option, the file and the field.
"""

from __future__ import annotations

import functools
import inspect
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import typer
from pydantic import ValidationError
from pydantic_core import to_jsonable_python
from typer._click.core import ParameterSource

import sim
from clients.cli.inputs import read_json
from clients.cli.options import choice_help, help_of
from clients.cli.scenario import PARTS as START_PARTS
from sim.settings import settings_of
from worker.settings import EvolutionSettings, from_json_dict

MODEL_PANEL = "Model (SPEC §1, §3, §4)"
#: What every command's settings file may hold; evolve and submit take the GA's too: every
#: other setting of the evolution settings but the mode (in declaration order).
MODEL_KEYS = ("grid", "scenario", "adapt", "body", "rules")


def ga_keys(settings_class: type = EvolutionSettings) -> tuple[str, ...]:
    """The GA's settings of the evolution settings ``settings_class`` (see :data:`GA_KEYS`)."""
    return tuple(k for k in settings_of(settings_class) if k not in (*MODEL_KEYS, "mode"))


GA_KEYS = ga_keys()
#: The parts of the model the options set, with their dataclasses.
PARTS: dict[str, type] = {"body": sim.Body, "rules": sim.Rules}
SETTINGS_HINT = "'--settings'"

#: One option's path in the settings' JSON form → (its JSON value, given on the command line).
Given = dict[tuple[str, ...], tuple[Any, bool]]


@dataclass(frozen=True)
class ModelOptions:
    """The model options of one command line: the ``--settings`` file's settings (``{}``
    without one), ``--adapt`` (None: not given) and the body and rules options given."""

    file: dict[str, Any] = field(default_factory=dict)
    adapt: sim.Adapt | None = None
    given: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def any(self) -> bool:
        """Whether any model option or a settings file was given."""
        return bool(self.file) or self.adapt is not None or any(self.given.values())

    def merged(self, options: Given | None = None) -> dict[str, Any]:
        """The settings' JSON form: the file's; then each of ``options`` that was given on the
        command line or that the file lacks; then ``--adapt`` and the body and rules options."""
        data: dict[str, Any] = json.loads(json.dumps(self.file))  # a deep copy
        for path, (value, explicit) in (options or {}).items():
            if explicit or not _has(data, path):
                _put(data, path, value)
        _one_terrain(data, (options or {}).get(("scenario", "step_height")), self.file)
        if self.adapt is not None:
            data["adapt"] = self.adapt.value
        for part, values in self.given.items():
            for name, value in values.items():
                _put(data, (part, name), value)
        return data


def _one_terrain(
    data: dict[str, Any], step_height: tuple[Any, bool] | None, file: dict[str, Any]
) -> None:
    """Leave out a ``scenario.step_height`` that only its option's default put beside a terrain
    set (``step_heights``, from the file or the command line): the two are exclusive, and the
    default says nothing."""
    scenario = data.get("scenario", {})
    given = step_height is not None and step_height[1]
    from_file = _has(file, ("scenario", "step_height"))
    if scenario.get("step_heights") is not None and not given and not from_file:
        scenario.pop("step_height", None)


#: A command's grid, scenario and GA option → its path in the settings' JSON form.
OPTION_PATHS: dict[str, tuple[str, ...]] = {
    **{name: (name,) for name in GA_KEYS},
    **{name: (part, name) for part, (cls, *_) in START_PARTS.items() for name in settings_of(cls)},
}


def command_line(ctx: typer.Context, **values: Any) -> Given:
    """The options ``values`` (by parameter name, see :data:`OPTION_PATHS`) as
    :meth:`ModelOptions.merged` takes them; None: an option not given, left out."""
    return {
        OPTION_PATHS[name]: (to_jsonable_python(value), explicit(ctx, name))
        for name, value in values.items()
        if value is not None
    }


#: The ``model`` default of a decorated command's own signature (the decorator passes one).
NO_MODEL_OPTIONS = ModelOptions()


def explicit(ctx: typer.Context, name: str) -> bool:
    """Whether the parameter ``name`` was given on the command line (or its environment)."""
    source = ctx.get_parameter_source(name)
    return source in (ParameterSource.COMMANDLINE, ParameterSource.ENVIRONMENT)


def build_settings(data: dict[str, Any], hint: str | None = None) -> EvolutionSettings:
    """The evolution settings of a JSON form, or ``typer.BadParameter`` naming the field."""
    try:
        return from_json_dict(EvolutionSettings, data)
    except ValidationError as exc:
        raise typer.BadParameter(validation_text(exc), param_hint=hint) from None


def validation_text(exc: ValidationError) -> str:
    """``body.mass: Input should be greater than 0`` (the first error)."""
    error = exc.errors()[0]
    where = ".".join(str(part) for part in error["loc"])
    return f"{where}: {error['msg']}" if where else str(error["msg"])


def load_settings(path: Path, keys: tuple[str, ...]) -> dict[str, Any]:
    """The settings of a ``--settings`` file (checked: the model refuses nothing in it), or
    ``typer.BadParameter`` naming the file and the field."""
    data = read_json(path, SETTINGS_HINT)
    if not isinstance(data, dict):
        raise typer.BadParameter(
            f"{path}: expected a JSON object of settings", param_hint=SETTINGS_HINT
        )
    unknown = [key for key in data if key not in keys]
    if unknown:
        raise typer.BadParameter(
            f"{path}: {unknown[0]}: not a setting this command takes from a file "
            f"({', '.join(keys)}; the mode is --mode)",
            param_hint=SETTINGS_HINT,
        )
    try:
        from_json_dict(EvolutionSettings, data)
    except ValidationError as exc:
        raise typer.BadParameter(
            f"{path}: {validation_text(exc)}", param_hint=SETTINGS_HINT
        ) from None
    return data


def model_options(keys: tuple[str, ...] = MODEL_KEYS) -> Callable[[Any], Any]:
    """Decorate a command that has a ``model: ModelOptions`` parameter: its command line gets
    ``--settings`` (a file of ``keys``), ``--adapt`` and the body and rules options instead."""

    def decorate(command: Callable[..., Any]) -> Callable[..., Any]:
        own = inspect.signature(command, eval_str=True)
        kept = [p for name, p in own.parameters.items() if name != "model"]
        added = _parameters()

        @functools.wraps(command)
        def wrapper(**kwargs: Any) -> Any:
            path = kwargs.pop("settings_file")
            adapt = kwargs.pop("adapt")
            given = {
                part: {
                    name: value
                    for name in settings_of(cls)
                    if (value := kwargs.pop(f"{part}_{name}")) is not None
                }
                for part, cls in PARTS.items()
            }
            for part, values in given.items():
                _check_options(PARTS[part], values)
            file = {} if path is None else load_settings(path, keys)
            return command(**kwargs, model=ModelOptions(file=file, adapt=adapt, given=given))

        parameters = [*kept, *added]
        wrapper.__signature__ = own.replace(parameters=parameters)  # type: ignore[attr-defined]
        wrapper.__annotations__ = {p.name: p.annotation for p in parameters}
        del wrapper.__wrapped__  # typer reads the signature above
        return wrapper

    return decorate


def _parameters() -> list[inspect.Parameter]:
    """``--settings``, ``--adapt`` and one option per body and rules setting (default None:
    not given)."""
    keyword = inspect.Parameter.KEYWORD_ONLY
    settings = Annotated[
        Path | None,
        typer.Option(
            "--settings",
            dir_okay=False,
            metavar="FILE",
            help="A JSON file of settings (grid, scenario, adapt, body, rules, …); the options "
            "given override it.",
            rich_help_panel=MODEL_PANEL,
        ),
    ]
    adapt = Annotated[
        sim.Adapt | None,
        typer.Option(
            "--adapt",
            case_sensitive=False,
            help=choice_help(
                EvolutionSettings, "adapt", f" [default: {EvolutionSettings().adapt.value}]"
            ),
            rich_help_panel=MODEL_PANEL,
        ),
    ]
    found = [
        inspect.Parameter("settings_file", keyword, default=None, annotation=settings),
        inspect.Parameter("adapt", keyword, default=None, annotation=adapt),
    ]
    for part, cls in PARTS.items():
        defaults = cls()
        for name, (kind, _) in settings_of(cls).items():
            option = typer.Option(
                f"--{name.replace('_', '-')}",
                metavar="INTEGER" if kind is int else "NUMBER",
                show_default=f"{getattr(defaults, name):g}",
                help=help_of(cls, name),
                rich_help_panel=MODEL_PANEL,
            )
            annotation = Annotated[kind | None, option]  # type: ignore[valid-type]
            found.append(inspect.Parameter(f"{part}_{name}", keyword, default=None,
                                           annotation=annotation))  # fmt: skip
    return found


def _check_options(cls: type, values: dict[str, Any]) -> None:
    """``typer.BadParameter`` naming the option of a body or rules value the model refuses."""
    try:
        from_json_dict(cls, values)
    except ValidationError as exc:
        error = exc.errors()[0]
        name = str(error["loc"][0]) if error["loc"] else next(iter(values))
        hint = f"'--{name.replace('_', '-')}'"
        raise typer.BadParameter(str(error["msg"]), param_hint=hint) from None


def _has(data: dict[str, Any], path: tuple[str, ...]) -> bool:
    node: Any = data
    for key in path:
        if not isinstance(node, dict) or key not in node:
            return False
        node = node[key]
    return True


def _put(data: dict[str, Any], path: tuple[str, ...], value: Any) -> None:
    node = data
    for key in path[:-1]:
        if not isinstance(node.get(key), dict):
            node[key] = {}
        node = node[key]
    node[path[-1]] = value
