"""The job options of evolve, submit, evaluate and analyze are those of the release: the same
names, defaults, bounds, help text and ``--help`` page as captured before their grid and
scenario options were generated from the declarations (``fixtures/cli_options.json``).

Refresh the fixture only when an option is meant to change::

    PYTHONPATH=. .venv/bin/python tests/clients/test_cli_options.py --write
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Any

import pytest
import typer
from typer.testing import CliRunner

from clients.cli.main import app

FIXTURE = Path(__file__).parent / "fixtures" / "cli_options.json"
COMMANDS = ("evolve", "submit", "evaluate", "analyze")
#: A fixed terminal, so that the ``--help`` page does not depend on the one running the tests.
TERMINAL = {"COLUMNS": "120", "TERM": "dumb", "NO_COLOR": "1"}


def _text(value: Any) -> Any:
    """A JSON form of a parameter's attribute (``repr`` without module paths otherwise)."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list | tuple):
        return [_text(v) for v in value]
    return re.sub(r"\b(?:[A-Za-z_]\w*\.)+([A-Za-z_]\w*)", r"\1", repr(value))


def parameters(command: str) -> list[dict[str, Any]]:
    """Every parameter of ``command`` as click sees it: flags, type, default, bounds, help."""
    return parameters_of(typer.main.get_command(app).commands[command])  # type: ignore[attr-defined]


def parameters_of(click_command: Any) -> list[dict[str, Any]]:
    """Every parameter of a click command (see :func:`parameters`)."""
    found = []
    for p in click_command.params:
        descriptor = getattr(p, "type_descriptor", None)
        info = getattr(descriptor, "parameter_info", None)
        found.append(
            {
                "name": p.name,
                "opts": list(p.opts),
                "secondary_opts": list(p.secondary_opts),
                "kind": type(p).__name__,
                "annotation": _text(getattr(descriptor, "annotation", None)),
                "parser": getattr(getattr(info, "parser", None), "__name__", None),
                "case_sensitive": getattr(info, "case_sensitive", None),
                "dir_okay": getattr(info, "dir_okay", None),
                "exists": getattr(info, "exists", None),
                "min": _text(getattr(p, "min", None)),
                "max": _text(getattr(p, "max", None)),
                "default": _text(p.default),
                "required": p.required,
                "help": getattr(p, "help", None),
                "metavar": p.metavar,
                "show_default": _text(getattr(p, "show_default", None)),
                "rich_help_panel": getattr(p, "rich_help_panel", None),
                "is_flag": getattr(p, "is_flag", None),
                "multiple": p.multiple,
                "nargs": p.nargs,
                "envvar": _text(p.envvar),
            }
        )
    return found


def help_page(command: str) -> str:
    """``slipevo COMMAND --help`` on a 120-column terminal without colour."""
    result = CliRunner().invoke(app, [command, "--help"], env=TERMINAL, terminal_width=120)
    assert result.exit_code == 0, result.output
    return result.output


def options_of(command: str) -> dict[str, Any]:
    """What the fixture holds of one command."""
    return {"parameters": parameters(command), "help": help_page(command)}


@pytest.fixture(scope="module")
def release() -> dict[str, Any]:
    data: dict[str, Any] = json.loads(FIXTURE.read_text(encoding="utf-8"))
    return data


@pytest.mark.parametrize("command", COMMANDS)
def test_parameters_are_the_releases(release: dict[str, Any], command: str) -> None:
    expected = {p["name"]: p for p in release[command]["parameters"]}
    found = {p["name"]: p for p in parameters(command)}
    assert list(found) == list(expected)  # the same options, in the same order
    for name, parameter in found.items():
        assert parameter == expected[name], name


@pytest.mark.parametrize("command", COMMANDS)
def test_help_page_is_the_releases(release: dict[str, Any], command: str) -> None:
    assert help_page(command) == release[command]["help"]


if __name__ == "__main__" and sys.argv[1:] == ["--write"]:
    FIXTURE.write_text(
        json.dumps({c: options_of(c) for c in COMMANDS}, indent=1, ensure_ascii=False) + "\n",
        encoding="utf-8",
    )
