"""The job options of evolve, submit, study submit, evaluate and analyze, as users rely on them,
against the settings' declarations (the dataclasses of sim/params.py and worker/settings.py):

- every setting a command takes has its option (``body.mass`` → ``--mass``);
- left out, an option is the declared default (the settings the command builds are the
  dataclasses' defaults; ``analyze`` leaves them to the job or SPEC), and the help shows that
  default and the setting's unit;
- a value outside the bounds is refused (exit status 2) with a message naming the option — the
  model's bounds for the commands that build settings here, a request's for ``analyze``, which
  checks what the service would — and a value at a bound reaches the settings;
- an enum option accepts exactly its enum's values.

What a command builds is caught where it leaves the command: the evaluator (evolve), the kernel
(evaluate), the analysis run (analyze) and the client's submit calls (submit, study submit), so
nothing runs and nothing is sent.
"""

from __future__ import annotations

import dataclasses
import functools
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import click
import pytest
import typer
from click.testing import CliRunner

import sim
from clients.cli.main import app
from sim.settings import Interval, Setting, settings_of
from worker.fitness import Aggregate, Criterion
from worker.settings import EvolutionSettings, from_json_dict

#: A wide terminal without colour, so that each option's help is on few lines.
TERMINAL = {"COLUMNS": "200", "TERM": "dumb", "NO_COLOR": "1"}
GENOME = "0,1,0,0.927211,0.3963,0,1,1,0.0400397,0.718711"
#: The parts of the settings that are settings dataclasses themselves, and their classes.
PARTS: dict[str, type] = {"grid": sim.Grid, "scenario": sim.Scenario, "body": sim.Body,
                          "rules": sim.Rules}  # fmt: skip
#: The GA's settings: the evolution's own, neither a part nor the mode or adapt.
GA = tuple(n for n in settings_of(EvolutionSettings) if n not in (*PARTS, "mode", "adapt"))

#: A setting's place in the settings: ("population",), ("body", "mass").
SettingPath = tuple[str, ...]


def paths(*, ga: bool, scenario_without: tuple[str, ...] = ()) -> list[SettingPath]:
    """The settings a command takes: the grid, scenario (but ``scenario_without``), body and
    rules settings, ``adapt``, and with ``ga`` the GA's."""
    found: list[SettingPath] = [(name,) for name in GA] if ga else []
    for part, cls in PARTS.items():
        excluded = scenario_without if part == "scenario" else ()
        found += [(part, name) for name in settings_of(cls) if name not in excluded]
    return [*found, ("adapt",)]


@dataclass(frozen=True)
class Command:
    """A command line before the options under test, the settings it takes, and whether it
    checks a request's bounds (``analyze``) rather than the model's."""

    argv: tuple[str, ...]
    takes: tuple[SettingPath, ...]
    request_bounds: bool = False


COMMANDS = {
    "evolve": Command(("evolve", "--mode", "online"), tuple(paths(ga=True))),
    "submit": Command(("submit", "--mode", "online"),
                      tuple(paths(ga=True, scenario_without=("shortcut",)))),
    "study submit": Command(("study", "submit", "--name", "s", "--mode", "online"),
                            tuple(paths(ga=True, scenario_without=("shortcut",)))),
    "evaluate": Command(("evaluate", "--mode", "online", "--genome", GENOME),
                        tuple(paths(ga=False, scenario_without=("step_heights",)))),
    "analyze": Command(("analyze", "stability_map", "--genome", GENOME),
                       tuple(paths(ga=False, scenario_without=("dt", "shortcut", "step_heights"))),
                       request_bounds=True),
}  # fmt: skip


@functools.cache
def slipevo() -> click.Command:
    """The ``slipevo`` command as click runs it (built once: typer builds it on every call)."""
    return typer.main.get_command(app)


def invoke(argv: list[str]) -> Any:
    """``slipevo ARGV`` on the fixed terminal."""
    return CliRunner().invoke(slipevo(), argv, env=TERMINAL, terminal_width=200)


def flag(path: SettingPath) -> str:
    """``("body", "mass")`` → ``--mass``."""
    return f"--{path[-1].replace('_', '-')}"


def declared(path: SettingPath) -> tuple[Any, Setting, Any]:
    """The type, declaration and default of the setting at ``path`` (from its dataclass)."""
    cls, owner = (EvolutionSettings, EvolutionSettings()) if len(path) == 1 else (
        PARTS[path[0]], PARTS[path[0]]())  # fmt: skip
    kind, setting = settings_of(cls)[path[-1]]
    return kind, setting, getattr(owner, path[-1])


def value_at(settings: Any, path: SettingPath) -> Any:
    for name in path:
        settings = getattr(settings, name)
    return settings


class StopError(Exception):
    """Raised where a command's settings leave it: nothing runs, nothing is sent."""


@pytest.fixture
def run(monkeypatch: pytest.MonkeyPatch) -> Callable[..., tuple[Any, Any]]:
    """``run(command, *options)`` → (the CLI result, what the command built: an
    :class:`EvolutionSettings`, or for analyze its :class:`AnalysisSpec`; None if refused)."""
    import clients.client
    import worker.analyses
    import worker.run

    built: list[Any] = []

    def settings_of_request(body: dict[str, Any]) -> EvolutionSettings:
        kept = {k: v for k, v in body.items() if k not in ("priority", "name")}
        return from_json_dict(EvolutionSettings, as_sent(kept))

    def caught(store: Callable[..., Any]) -> Callable[..., Any]:
        def stop(*args: Any, **kwargs: Any) -> Any:
            built.append(store(*args, **kwargs))
            raise StopError

        return stop

    monkeypatch.setattr(worker.run, "evaluator_for", caught(lambda settings, *_, **__: settings))
    monkeypatch.setattr(sim, "evaluate", caught(
        lambda genomes, mode, **parts: EvolutionSettings(mode=mode, **parts)))  # fmt: skip
    monkeypatch.setattr(worker.analyses, "run_analysis", caught(lambda spec, runner: spec))
    client = clients.client.SlipevoClient
    monkeypatch.setattr(client, "submit", caught(
        lambda self, body, **_: settings_of_request(body)))  # fmt: skip
    monkeypatch.setattr(client, "submit_study", caught(
        lambda self, body, **_: settings_of_request(body["base"])))  # fmt: skip

    def run_command(command: str, *options: str) -> tuple[Any, Any]:
        built.clear()
        argv = [*COMMANDS[command].argv, *options]
        result = invoke(argv)
        if built:
            assert isinstance(result.exception, StopError), result.output
            return result, built[0]
        return result, None

    return run_command


def as_sent(value: Any) -> Any:
    """Enums of a request body as their values (what the client sends as JSON)."""
    if isinstance(value, dict):
        return {k: as_sent(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [as_sent(v) for v in value]
    return value.value if isinstance(value, StrEnum) else value


def cases(predicate: Callable[[str, SettingPath], bool] = lambda c, p: True) -> Iterator[Any]:
    for command, spec in COMMANDS.items():
        for path in spec.takes:
            if predicate(command, path):
                yield pytest.param(command, path, id=f"{command}:{'.'.join(path)}")


# -- every option exists -----------------------------------------------------------------------


def options_of(command: str) -> set[str]:
    """Every flag of ``command`` (as click parses them)."""
    found: Any = slipevo()
    for name in COMMANDS[command].argv[: 2 if command == "study submit" else 1]:
        found = found.commands[name]
    return {opt for p in found.params for opt in (*p.opts, *p.secondary_opts)}


@pytest.mark.parametrize("command", COMMANDS)
def test_every_setting_has_its_option(command: str) -> None:
    flags = options_of(command)
    for path in COMMANDS[command].takes:
        assert flag(path) in flags, (command, path)
    assert "--mode" in flags and "--settings" in flags
    if ("scenario", "shortcut") in COMMANDS[command].takes:
        assert "--no-shortcut" in flags


# -- defaults ----------------------------------------------------------------------------------


@pytest.mark.parametrize("command", [c for c in COMMANDS if c != "analyze"])
def test_left_out_every_option_is_the_declared_default(
    run: Callable[..., tuple[Any, Any]], command: str
) -> None:
    _, built = run(command)
    assert built == EvolutionSettings(mode=sim.Mode.ONLINE)


def test_analyze_left_out_takes_spec_defaults(run: Callable[..., tuple[Any, Any]]) -> None:
    _, spec = run("analyze")
    assert (spec.mode, spec.adapt) == (sim.Mode.ONLINE, EvolutionSettings().adapt)
    for part, cls in PARTS.items():
        assert getattr(spec, part) == cls(), part


@pytest.mark.parametrize("command", ["evolve", "submit", "evaluate"])
def test_mode_is_required(run: Callable[..., tuple[Any, Any]], command: str) -> None:
    result = invoke([a for a in COMMANDS[command].argv if a not in ("--mode", "online")])
    assert result.exit_code == 2 and "'--mode'" in result.output


@functools.cache
def help_blocks(command: str) -> dict[str, str]:
    """``--help`` of ``command`` as flag → the text of its row (wrapped lines joined)."""
    argv = [*COMMANDS[command].argv[: 2 if command == "study submit" else 1], "--help"]
    result = invoke(argv)
    assert result.exit_code == 0, result.output
    blocks: dict[str, str] = {}
    current = None
    for line in result.output.splitlines():
        if not line.startswith("│"):
            current = None
            continue
        body = line.strip("│ ").removeprefix("* ").strip()
        indent = len(line) - len(line.lstrip("│ *"))
        if body.startswith("-") and indent <= 6:
            current = body.split()[0]
            blocks[current] = body
        elif current is not None:
            blocks[current] += " " + body
    return {key: " ".join(text.split()) for key, text in blocks.items()}


def shown_default(text: str) -> str | None:
    """The default a row shows: ``[default: (80)]``, ``[default: 100.0]`` or, for
    analyze's job options, ``[80, or the job's]``."""
    found = re.search(r"\[default: \(?([^\]]*?)\)?\]", text) or re.search(
        r"\[([^\]]*), or the job's\]", text
    )
    return None if found is None else found.group(1)


def same_default(shown: str, default: Any) -> bool:
    if isinstance(default, sim.Axis):
        return sim.Axis.parse(shown) == default
    if isinstance(default, bool):
        return shown in ({"shortcut", "True"} if default else {"no-shortcut", "False"})
    if isinstance(default, StrEnum):
        return shown == default.value
    return float(shown) == float(default)


@pytest.mark.parametrize(("command", "path"), list(cases(lambda c, p: p[-1] != "step_heights")))
def test_the_help_shows_the_unit_and_default(command: str, path: SettingPath) -> None:
    text = help_blocks(command)[flag(path)]
    _, setting, default = declared(path)
    if setting.unit:
        assert f"; {setting.unit}" in text, text
    shown = shown_default(text)
    assert shown is not None and same_default(shown, default), (text, default)


# -- bounds ------------------------------------------------------------------------------------


def enforced(command: str, path: SettingPath) -> Interval:
    """The bounds ``command`` checks itself: a request's for analyze, else the model's (a run
    evaluates at least one generation: the request's lower bound of ``generations``)."""
    _, setting, _ = declared(path)
    if COMMANDS[command].request_bounds:
        return setting.request
    if path == ("generations",):
        return Interval(ge=setting.request.ge, le=setting.bounds.le)
    return setting.bounds


def outside_and_edge(kind: type, bounds: Interval) -> Iterator[tuple[Any, Any]]:
    """(a value just outside, the nearest value inside) for each side of ``bounds``."""
    step = 1 if kind is int else None

    def near(x: float, sign: int) -> float:
        return x + sign * (step or 1e-6 * max(1.0, abs(x)))

    if bounds.gt is not None:
        yield bounds.gt, near(bounds.gt, +1)
    if bounds.ge is not None:
        yield near(bounds.ge, -1), bounds.ge
    if bounds.lt is not None:
        yield bounds.lt, near(bounds.lt, -1)
    if bounds.le is not None:
        yield near(bounds.le, +1), bounds.le


def numeric(command: str, path: SettingPath) -> bool:
    kind, setting, _ = declared(path)
    return kind in (int, float) and setting.count is None


@pytest.mark.parametrize(("command", "path"), list(cases(numeric)))
def test_values_outside_the_bounds_are_refused_naming_the_option(
    run: Callable[..., tuple[Any, Any]], command: str, path: SettingPath
) -> None:
    kind, _, _ = declared(path)
    named = [f"'{flag(path)}'"]  # analyze: the field, past the model's bounds (as the service)
    named += [f"{'.'.join(path)}:"] if COMMANDS[command].request_bounds else []
    for outside, edge in outside_and_edge(kind, enforced(command, path)):
        result, built = run(command, f"{flag(path)}={kind(outside)}")
        assert result.exit_code == 2 and built is None, (outside, result.output)
        assert any(n in result.output for n in named), result.output
        assert result.output.count("\n") == 1, result.output
        _, built = run(command, f"{flag(path)}={kind(edge)}")
        assert built is not None and value_at(built, path) == kind(edge), edge


@pytest.mark.parametrize("command", ["evolve", "submit", "study submit"])
def test_a_terrain_set_has_the_request_bounds(
    run: Callable[..., tuple[Any, Any]], command: str
) -> None:
    _, setting, _ = declared(("scenario", "step_heights"))
    bounds, count = setting.request, setting.count
    assert bounds.ge is not None and bounds.le is not None and count is not None
    assert count.le is not None
    for heights in ([bounds.ge - 1], [0.0, bounds.le + 1], [0.0] * (count.le + 1)):
        result, built = run(command, f"--step-heights={','.join(map(str, heights))}")
        assert result.exit_code == 2 and built is None, result.output
        assert "'--step-heights'" in result.output
    edge = [bounds.ge, bounds.le] + [0.0] * (count.le - 2)
    _, built = run(command, f"--step-heights={','.join(map(str, edge))}")
    assert built.scenario.step_heights == tuple(edge)


# -- enums -------------------------------------------------------------------------------------

ENUMS: dict[SettingPath, type[StrEnum]] = {
    ("mode",): sim.Mode,
    ("adapt",): sim.Adapt,
    ("criterion",): Criterion,
    ("aggregate",): Aggregate,
}


def enum_cases() -> Iterator[Any]:
    for command, spec in COMMANDS.items():
        for path in ENUMS:
            if path in spec.takes or path == ("mode",):
                yield pytest.param(command, path, id=f"{command}:{path[0]}")


@pytest.mark.parametrize(("command", "path"), list(enum_cases()))
def test_an_enum_option_takes_exactly_its_values(
    run: Callable[..., tuple[Any, Any]], command: str, path: SettingPath
) -> None:
    enum = ENUMS[path]
    text = help_blocks(command)[flag(path)]
    choices = re.search(r"<([a-z_|]+)>", text)
    assert choices is not None and choices.group(1).split("|") == [e.value for e in enum]
    for member in enum:
        _, built = run(command, flag(path), member.value.upper())  # not case-sensitive
        assert value_at(built, path) is member
    result, built = run(command, flag(path), "nonsense")
    assert result.exit_code == 2 and built is None and f"'{flag(path)}'" in result.output


def test_the_option_tables_cover_every_declared_setting() -> None:
    """Each settings dataclass field is a setting some command takes (a new one is not missed)."""
    taken = {path for spec in COMMANDS.values() for path in spec.takes}
    declared_paths = (
        {(name,) for name in GA}
        | {("adapt",)}
        | {(part, f.name) for part, cls in PARTS.items() for f in dataclasses.fields(cls)}
    )
    assert declared_paths == taken
