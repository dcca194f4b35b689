"""``--vary PATH=V1,V2,…``: the varied fields of a study on the command line.

Each ``--vary`` names one field of the job request by its dotted path (``seed``, ``criterion``,
``body.mass``, ``grid.angles.count``, ``scenario.step_heights``, …) and the values it takes,
separated by commas. The option is repeatable; the study is the full factorial of the options in
the order given, the first one slowest (the service's order, see ``POST /v1/studies``).

Each value is read as JSON where it is JSON and as a plain string otherwise:

- ``--vary body.mass=70,80.5,90``: the numbers 70, 80.5 and 90;
- ``--vary criterion=success_rate,recovery_time``: two strings (``"a,b"`` in double quotes is
  one string with a comma);
- ``--vary adapt=both,none`` and ``--vary rules.threshold=0.01,1e-3``;
- a list value is written in brackets, as JSON, and the commas inside the brackets stay in it:
  ``--vary 'scenario.step_heights=null,[0,-0.5,-1,-2.5]'`` is flat ground (no terrain set)
  against the terrain set of four heights; ``[0],[0,-0.5]`` two terrain sets;
- an object value is JSON in braces: ``--vary 'grid.angles={"min":60,"max":80,"count":3}'``.

Quote the option in a shell when a value has brackets, braces, spaces or double quotes (the
shell would otherwise expand or split them). The service checks the paths and every variant
(an unknown field or a value the model refuses is its 422); here only the form is checked, and
a bad one is ``typer.BadParameter`` naming ``--vary`` (one ``error:`` line, exit status 2).
"""

from __future__ import annotations

import json
import math
import re
from typing import Any, NoReturn

import typer

__all__ = ["VARY_HINT", "VARY_METAVAR", "parse_values", "parse_vary", "split_values"]

VARY_HINT = "'--vary'"
VARY_METAVAR = "PATH=V1,V2,…"
#: A field path: dotted names (``body.mass``).
_PATH = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*")
_CLOSING = {"[": "]", "{": "}"}


def _bad(message: str) -> typer.BadParameter:
    return typer.BadParameter(message, param_hint=VARY_HINT)


def parse_vary(texts: list[str] | tuple[str, ...]) -> dict[str, list[Any]]:
    """The ``vary`` object of a study request from the ``--vary`` options, in their order:
    ``["body.mass=70,80", "seed=1,2"]`` → ``{"body.mass": [70, 80], "seed": [1, 2]}``."""
    vary: dict[str, list[Any]] = {}
    for text in texts:
        path, values = parse_one(text)
        if path in vary:
            raise _bad(f"{path} is varied twice; give all its values in one --vary {path}=…")
        vary[path] = values
    return vary


def parse_one(text: str) -> tuple[str, list[Any]]:
    """One ``PATH=V1,V2,…`` → (path, values)."""
    path, sep, rest = text.partition("=")
    path = path.strip()
    if not sep:
        raise _bad(f"expected {VARY_METAVAR}, got {text!r} (no '=')")
    if not _PATH.fullmatch(path):
        shown = repr(path) if path else "nothing"
        raise _bad(f"expected a field path such as body.mass before '=', got {shown} in {text!r}")
    try:
        return path, parse_values(rest)
    except ValueError as exc:
        raise _bad(f"{path}: {exc}") from None


def parse_values(text: str) -> list[Any]:
    """``70,[0,-0.5],"a,b",online`` → ``[70, [0, -0.5], "a,b", "online"]`` (see the module);
    ValueError saying what is wrong."""
    items = split_values(text)
    return [_value(item) for item in items]


def split_values(text: str) -> list[str]:
    """``text`` split at the commas outside brackets, braces and double-quoted strings; each
    item stripped. ValueError for an empty item or unbalanced brackets, braces or quotes."""
    items: list[str] = []
    open_: list[str] = []
    quoted = escaped = False
    start = 0
    for i, char in enumerate(text):
        if quoted:
            escaped, quoted = (False, True) if escaped else (char == "\\", char != '"')
        elif char == '"':
            quoted = True
        elif char in _CLOSING:
            open_.append(char)
        elif char in "]}":
            if not open_ or _CLOSING[open_.pop()] != char:
                raise ValueError(f"unbalanced {char!r} in {text!r}")
        elif char == "," and not open_:
            items.append(text[start:i])
            start = i + 1
    if quoted:
        raise ValueError(f"unclosed '\"' in {text!r}")
    if open_:
        raise ValueError(f"unclosed {open_[-1]!r} in {text!r}")
    items.append(text[start:])
    items = [item.strip() for item in items]
    if not any(items):
        raise ValueError("no values after '='")
    if "" in items:
        raise ValueError(f"an empty value in {text!r} (value {items.index('') + 1})")
    return items


def _value(item: str) -> Any:
    """One value: its JSON (a number, a string, true/false/null, a list, an object), a number
    Python reads (``.5``, ``+5``), or else the text itself as a string (``online``)."""
    try:
        return json.loads(item, parse_constant=_not_finite)
    except json.JSONDecodeError as exc:
        if item[0] in '"[{':
            raise ValueError(f"{item} is not valid JSON ({exc.msg})") from None
    try:
        number = float(item)
    except ValueError:
        return item
    if not math.isfinite(number):
        _not_finite(item)
    return number


def _not_finite(constant: str) -> NoReturn:
    raise ValueError(f"{constant} is not a finite number")
