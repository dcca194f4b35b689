"""Request models derived from the settings dataclasses (one declaration per setting, see
:mod:`sim.settings`): each field's type, default, description (meaning, unit, bounds) and
request bounds come from its dataclass field; the dataclass itself checks what spans fields
(e.g. an axis's max above its min), so that a request is refused for exactly what the model
refuses, within a request's limits.
"""

from __future__ import annotations

import dataclasses
import enum
from types import EllipsisType
from typing import Annotated, Any, ClassVar, Self

from annotated_types import Interval
from pydantic import BaseModel, Field, PrivateAttr, StrictBool, create_model, model_validator

from service.schemas.common import STRICT, Float, Int
from sim.settings import Setting, describe, interval_text, settings_of


class SettingsIn(BaseModel):
    """A request model of the settings dataclass :attr:`settings_class` (see
    :func:`request_model`); :meth:`value` is the dataclass it describes."""

    model_config = STRICT
    settings_class: ClassVar[type]
    #: Field name → its setting as the request sees it (with the unit and limits it
    #: ``inherit``\ s); the fields that are not settings are not in it.
    declared: ClassVar[dict[str, Setting]] = {}
    #: Fields added after requests were first fingerprinted, left out of the idempotency
    #: fingerprint at their defaults (:mod:`service.schemas.fingerprint`): a base's own, and
    #: those whose setting is declared ``omit_default`` (added to the settings later).
    added_fields: ClassVar[tuple[str, ...]] = ()
    _value: Any = PrivateAttr(default=None)  # the dataclass, built once by the validator

    def settings_values(self) -> dict[str, Any]:
        """The fields of the dataclass: nested request models as their dataclasses."""
        names = {f.name for f in dataclasses.fields(self.settings_class)}
        values = {}
        for name in type(self).model_fields:
            if name in names:
                value = getattr(self, name)
                values[name] = value.value() if isinstance(value, SettingsIn) else value
        return values

    def value(self) -> Any:
        """The settings dataclass of this request (``ValueError`` if the model refuses it),
        built once."""
        if self._value is None:
            self._value = self.settings_class(**self.settings_values())
        return self._value

    @model_validator(mode="after")
    def _model_accepts(self) -> Self:
        self.value()
        return self


def request_model(
    cls: type,
    name: str,
    *,
    doc: str | None = None,
    base: type[SettingsIn] = SettingsIn,
    exclude: tuple[str, ...] = (),
    required: tuple[str, ...] = (),
    nested: dict[str, type[SettingsIn]] | None = None,
    parent: Setting | None = None,
    defaults: object | None = None,
    extra: dict[str, Any] | None = None,
    order: tuple[str | EllipsisType, ...] = (...,),
) -> type[SettingsIn]:
    """The request model ``name`` of the settings dataclass ``cls``: one field per setting but
    ``exclude`` (those take the dataclass's defaults), ``required`` ones without a default,
    ``nested`` request models for dataclass-valued fields; ``parent``: the setting of the field
    that holds ``cls``, whose unit and limits the ``inherit`` settings take; ``defaults``: an
    instance whose values are the defaults (else the dataclass's own); ``extra``: fields that
    are not settings (name → (annotation, default)); ``order``: the fields' order (a request's
    JSON form, e.g. an idempotency fingerprint, keeps it), where ``...`` stands for every field
    it does not name, in declaration order (the settings', then ``extra``'s); by default the
    declaration order. ``TypeError`` when ``order`` names a field twice or one the model does
    not have, or leaves one out without a ``...``: no declared setting is silently dropped."""
    fields: dict[str, Any] = {}
    declared: dict[str, Setting] = {}
    for field_name, (kind, setting) in settings_of(cls).items():
        if field_name in exclude:
            continue
        if nested and field_name in nested:
            model = nested[field_name]
            fields[field_name] = (model, Field(default_factory=model, description=setting.doc))
            continue
        own = setting
        if setting.inherit and parent is not None:
            own = dataclasses.replace(setting, unit=parent.unit, limits=parent.limits)
        declared[field_name] = own
        default = _default(cls, field_name, defaults, field_name in required)
        if own.count is not None:
            fields[field_name] = (list_annotation(own), request_field(own, default, each=True))
            continue
        fields[field_name] = (_annotation(kind), request_field(own, default))
    fields.update(extra or {})
    fields = {field_name: fields[field_name] for field_name in ordered(name, list(fields), order)}
    model = create_model(name, __base__=base, __doc__=doc or cls.__doc__, **fields)
    model.settings_class = cls
    model.declared = declared
    later = tuple(f for f, (_, setting) in settings_of(cls).items() if setting.omit_default)
    model.added_fields = (*base.added_fields, *(f for f in later if f in fields))
    return model


def ordered(model: str, names: list[str], order: tuple[str | EllipsisType, ...]) -> list[str]:
    """``names`` (the fields of the request model ``model``) in ``order``, where ``...`` stands
    for those it does not name; ``TypeError`` for a name twice, an unknown one, or one left out
    without a ``...``."""
    named = [name for name in order if name is not ...]
    twice = sorted({name for name in named if named.count(name) > 1})
    unknown = [name for name in named if name not in names]
    rest = [name for name in names if name not in named]
    missing = [] if ... in order else rest
    if twice or unknown or missing:
        found = (("named twice", twice), ("unknown", unknown), ("missing", missing))
        problems = [f"{what}: {', '.join(which)}" for what, which in found if which]
        raise TypeError(f"the order of {model}'s fields is wrong ({'; '.join(problems)})")
    out: list[str] = []
    for name in order:
        out.extend(rest if name is ... else [name])
    return out


def request_field(setting: Setting, default: Any = ..., *, each: bool = False) -> Any:
    """A pydantic ``Field`` of one setting: its default, description and request bounds
    (``each``: a setting of several numbers, whose bounds :func:`list_annotation` puts on each
    value; the description names them and the count)."""
    bounds: Interval = setting.request
    given = {"gt": bounds.gt, "ge": bounds.ge, "lt": bounds.lt, "le": bounds.le}
    limits: dict[str, Any] = {name: v for name, v in given.items() if v is not None}
    if each:
        count = interval_text(setting.count or Interval())
        text = f"{describe(setting, Interval())}; {count} values, each {interval_text(bounds)}"
        limits = {}
    else:
        text = describe(setting, bounds)
    if default is not ...:
        limits["default"] = default
    return Field(description=text, **limits)


def list_annotation(setting: Setting) -> Any:
    """The request type of a setting of several numbers: a list of ``count`` numbers, each
    within the setting's request bounds, or null."""
    bounds: Interval = setting.request
    count: Interval = setting.count or Interval()
    sides: dict[str, Any] = {"gt": bounds.gt, "ge": bounds.ge, "lt": bounds.lt, "le": bounds.le}
    item = Annotated[Float, Field(**{k: v for k, v in sides.items() if v is not None})]
    length: dict[str, Any] = {"min_length": count.ge, "max_length": count.le}
    sized = Field(**{k: v for k, v in length.items() if v is not None})
    return Annotated[list[item], sized] | None


def _default(cls: type, name: str, defaults: object | None, required: bool) -> Any:
    if required:
        return ...
    if defaults is not None:
        return getattr(defaults, name)
    f = next(f for f in dataclasses.fields(cls) if f.name == name)
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return f.default if f.default is not dataclasses.MISSING else ...


def _annotation(kind: Any) -> Any:
    """The strict request type of a setting's type (see :mod:`service.schemas.common`)."""
    if kind is bool:
        return StrictBool
    if kind is int:
        return Int
    if kind is float:
        return Float
    if isinstance(kind, type) and issubclass(kind, enum.Enum):
        return kind
    raise TypeError(f"no request type for {kind!r}")
