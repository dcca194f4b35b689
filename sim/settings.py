"""How a setting is declared: once, on its frozen dataclass field, with type, unit, default and
bounds::

    dt: Annotated[float, Setting("s", "RK4 step of the stance phase", gt=0, le=0.01,
                                 limits=Interval(ge=1e-5))] = 1e-3

- the field's type and default are the dataclass's;
- ``gt``/``ge``/``lt``/``le`` are the model's bounds: :func:`check` enforces them (and that a
  number is finite) when the dataclass is built, and pydantic reads them (a :class:`Setting` is
  ``annotated_types`` grouped metadata) when it validates the dataclass;
- ``limits`` are tighter bounds for a request (the service's API and ``slipevo analyze``), e.g.
  the most a request may ask of the model; :attr:`Setting.request` is the interval a request
  accepts (the tighter of the two on each side, and a number that must be > 0 at least
  :data:`SMALLEST`, so that no subnormal or vanishing number gets through);
- ``inherit`` marks a field whose unit and limits are those of the field holding its dataclass
  (an :class:`sim.params.Axis`'s ``min`` and ``max`` take the unit and limits of the grid axis);
- a setting of several numbers (``tuple[float, ...]``, or ``None``): the bounds apply to each
  value and ``count`` bounds how many there are;
- ``help``: a fuller help than ``doc`` for the command line (shown as written) and the
  dashboard's form, where the meaning alone says too little (e.g. what each choice of an enum
  does); ``doc`` stays the API's description;
- ``omit_default`` marks a setting added after documents were written: the JSON form leaves it
  out while it is at its default (:func:`omit_defaults`), so that an older document re-dumps as
  it was, and reading one without it takes the default.

Everything else (the API's request models, ``GET /v1/defaults``, the command-line help and the
JSON round trip) is derived from these declarations.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import typing
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import annotated_types
from annotated_types import Interval

#: The smallest value a request may give a number that must be > 0 (each setting's limits may
#: ask for more): far below any meaningful value of a setting (none is below 1e-5 in SPEC's
#: units), far above the subnormal numbers (below 2.2e-308), which lose precision and turn
#: products and quotients into zero or infinity.
SMALLEST = 1e-9

#: pydantic's configuration of every settings dataclass (``__pydantic_config__``): a JSON form
#: with a key the dataclass does not know is refused, not silently ignored.
CONFIG: dict[str, Any] = {"extra": "forbid"}

__all__ = [
    "CONFIG",
    "SMALLEST",
    "Interval",
    "Setting",
    "check",
    "describe",
    "interval_text",
    "omit_defaults",
    "positive",
    "settings_of",
    "tighter",
    "within",
]


@dataclass(frozen=True)
class Setting(annotated_types.GroupedMetadata):
    """One setting's unit, meaning and bounds (see the module docstring)."""

    unit: str
    doc: str
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    limits: Interval | None = None
    inherit: bool = False
    count: Interval | None = None
    omit_default: bool = False
    help: str = ""

    @property
    def bounds(self) -> Interval:
        """The model's bounds."""
        return Interval(gt=self.gt, ge=self.ge, lt=self.lt, le=self.le)

    @property
    def request(self) -> Interval:
        """The bounds a request accepts: the tighter of the model's and the limits on each side,
        and at least :data:`SMALLEST` for a number that must be > 0."""
        return positive(tighter(self.bounds, self.limits or Interval()))

    def __iter__(self) -> Iterator[object]:
        yield from self.bounds


def tighter(a: Interval, b: Interval) -> Interval:
    """The intersection of two intervals, each side stated once (``gt`` wins a tie)."""
    lower = _pick([("gt", a.gt), ("ge", a.ge), ("gt", b.gt), ("ge", b.ge)], max)
    upper = _pick([("lt", a.lt), ("le", a.le), ("lt", b.lt), ("le", b.le)], min)
    return Interval(**dict(lower + upper))


def positive(interval: Interval) -> Interval:
    """``interval`` with a lower side of ``> 0`` made ``>= SMALLEST``."""
    if interval.gt == 0:
        return Interval(ge=SMALLEST, lt=interval.lt, le=interval.le)
    return interval


def _pick(sides: list[tuple[str, Any]], best: Any) -> list[tuple[str, Any]]:
    given = [(name, value) for name, value in sides if value is not None]
    if not given:
        return []
    value = best(v for _, v in given)
    strict = any(name in ("gt", "lt") and v == value for name, v in given)
    return [(given[0][0][0] + ("t" if strict else "e"), value)]


def interval_text(interval: Interval) -> str:
    """``> 0``, ``>= 1``, ``<= 5``, ``in (0, 0.01]``; empty when unbounded."""
    low = ("(", interval.gt) if interval.gt is not None else ("[", interval.ge)
    high = (")", interval.lt) if interval.lt is not None else ("]", interval.le)
    if low[1] is not None and high[1] is not None:
        return f"in {low[0]}{low[1]:g}, {high[1]:g}{high[0]}"
    if low[1] is not None:
        return f"{'>' if low[0] == '(' else '>='} {low[1]:g}"
    if high[1] is not None:
        return f"{'<' if high[0] == ')' else '<='} {high[1]:g}"
    return ""


def describe(setting: Setting, interval: Interval | None = None, unit: str | None = None) -> str:
    """``"RK4 step of the stance phase; s, in (0, 0.01]"``: doc, unit and bounds in one line."""
    bounds = interval_text(setting.bounds if interval is None else interval)
    tail = ", ".join(part for part in (setting.unit if unit is None else unit, bounds) if part)
    return f"{setting.doc}; {tail}" if tail else setting.doc


_DECLARED: dict[type, dict[str, tuple[Any, Setting]]] = {}


def settings_of(cls: type) -> dict[str, tuple[Any, Setting]]:
    """Field name → (type, :class:`Setting`) of the dataclass ``cls``, in field order."""
    if cls not in _DECLARED:
        _DECLARED[cls] = _declared(cls)
    return _DECLARED[cls]


def _declared(cls: type) -> dict[str, tuple[Any, Setting]]:
    hints = typing.get_type_hints(cls, include_extras=True)
    found = {}
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        if typing.get_origin(hint) is typing.Annotated:
            kind, *metadata = typing.get_args(hint)
            for item in metadata:
                if isinstance(item, Setting):
                    found[f.name] = (kind, item)
    return found


def check(obj: object) -> None:
    """Raise ``ValueError("Cls.name must be …, got …")`` unless every number setting of the
    dataclass instance ``obj`` is finite and within its bounds, and one that must be > 0 not
    subnormal (each value of a setting of several numbers, and their count within ``count``)."""
    name = type(obj).__name__
    for field_name, (kind, setting) in settings_of(type(obj)).items():
        value = getattr(obj, field_name)
        label = f"{name}.{field_name}"
        if isinstance(value, tuple) and setting.count is not None:
            if not within(len(value), setting.count):
                raise ValueError(
                    f"{label} must hold {interval_text(setting.count)} values, got {len(value)}"
                )
            for item in value:
                _check_number(f"{label} values", item, setting)
        elif kind in (int, float) and not isinstance(value, bool):
            _check_number(label, value, setting)


def _check_number(label: str, value: Any, setting: Setting) -> None:
    if not math.isfinite(value):
        raise ValueError(f"{label} must be finite, got {value!r}")
    if setting.gt == 0 and 0 < value < sys.float_info.min:  # > 0, but not a number's worth
        raise ValueError(f"{label} must not be subnormal (0 < x < 2.2e-308), got {value!r}")
    if not within(value, setting.bounds):
        unit = f" {setting.unit}" if setting.unit else ""
        raise ValueError(f"{label} must be {interval_text(setting.bounds)}{unit}, got {value!r}")


def omit_defaults(value: object, data: dict[str, Any]) -> dict[str, Any]:
    """``data``, the JSON form of the settings dataclass ``value``, without the ``omit_default``
    settings that are at their default (in nested settings dataclasses too)."""
    if not dataclasses.is_dataclass(value) or isinstance(value, type):
        return data
    declared = settings_of(type(value))
    out = dict(data)
    for f in dataclasses.fields(value):
        if f.name not in out:
            continue
        item = getattr(value, f.name)
        setting = declared.get(f.name, (None, None))[1]
        if setting is not None and setting.omit_default and item == _field_default(f):
            del out[f.name]
        elif isinstance(out[f.name], dict):
            out[f.name] = omit_defaults(item, out[f.name])
    return out


def _field_default(f: dataclasses.Field[Any]) -> Any:
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return f.default


def within(value: Any, interval: Interval) -> bool:
    """Whether ``value`` lies in ``interval``."""
    return (
        (interval.gt is None or value > interval.gt)
        and (interval.ge is None or value >= interval.ge)
        and (interval.lt is None or value < interval.lt)
        and (interval.le is None or value <= interval.le)
    )
