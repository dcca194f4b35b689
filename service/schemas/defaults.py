"""Schema of ``GET /v1/defaults``: a job request's defaults and every field's bounds, kind,
choices, unit and help, derived from the request models (and so from the settings' one
declaration, :mod:`sim.settings`): the dashboard's form builds its fields from it; and the
statuses' words (:mod:`service.choices`), so that the dashboard copies none of them."""

from __future__ import annotations

import enum
import functools
import types
import typing
from typing import Any

import annotated_types
from pydantic import BaseModel, Field, TypeAdapter
from pydantic.fields import FieldInfo

from service.choices import JobStatus
from service.schemas.jobs import JobCreate
from service.schemas.settings import SettingsIn
from sim.settings import Setting


class Kind(enum.StrEnum):
    """What a request field takes (a form's control for it)."""

    INTEGER = "integer"
    NUMBER = "number"
    LIST = "list"  # a list of numbers, e.g. scenario.step_heights
    CHOICE = "choice"  # one of ``choices`` (an enum)
    BOOLEAN = "boolean"
    TEXT = "text"


class FieldPublic(BaseModel):
    """One request field: its meaning and unit, default and bounds (null: unbounded); for a
    list of numbers (e.g. ``scenario.step_heights``) the bounds of each value and how many
    values it takes; what it takes (``kind``, the ``choices`` of an enum), its meaning alone
    (``help``) and its unit, from its setting's declaration (null: a field that is not a
    setting, e.g. priority), and whether a request must give it."""

    description: str | None
    default: int | float | list[float] | str | None = None
    gt: int | float | None = None
    ge: int | float | None = None
    lt: int | float | None = None
    le: int | float | None = None
    min_count: int | None = None
    max_count: int | None = None
    kind: Kind
    choices: list[str] | None = None
    unit: str | None = None
    help: str | None = None
    required: bool = False


class StatusesPublic(BaseModel):
    """The states of a job, and of a study (the same words)."""

    all: list[JobStatus] = Field(description="every state, in the queue's order")
    finished: list[JobStatus] = Field(description="the final states: nothing changes after them")


class DefaultsPublic(BaseModel):
    """What a form needs to propose a job request."""

    job: JobCreate = Field(
        description="a JobCreate body of the defaults, every field given (mode, criterion and "
        "generations: those of the evolution settings)"
    )
    fields: dict[str, FieldPublic] = Field(
        description="every field of JobCreate by its dotted path, e.g. grid.angles.min, in the "
        "request's order (a form shows them so)"
    )
    statuses: StatusesPublic = Field(description="the words of a job's and a study's status")


@functools.cache
def job_defaults() -> DefaultsPublic:
    """The defaults and bounds of a job request (derived from the declarations once)."""
    job = default_job(JobCreate)
    return DefaultsPublic(
        job=job,  # type: ignore[arg-type]
        fields=fields_of(JobCreate, job),
        statuses=_statuses(),
    )


def default_job(model: type[SettingsIn]) -> SettingsIn:
    """The job request ``model`` (``JobCreate``, or one of other evolution settings) of the
    defaults: its required fields (mode, criterion, generations) the settings' own."""
    settings = model.settings_class()
    required = {name: getattr(settings, name) for name, info in model.model_fields.items()
                if info.is_required()}  # fmt: skip
    return model.model_validate(required)


def fields_of(model: type[SettingsIn], job: SettingsIn) -> dict[str, FieldPublic]:
    """Every field of the request ``job`` of ``model`` by its dotted path (see
    :class:`DefaultsPublic`)."""
    body = _every_field(model, job.model_dump(mode="json"))
    return dict(_fields(model, body, ""))


def _statuses() -> StatusesPublic:
    """Every status and the finished ones, in the enum's order."""
    return StatusesPublic(all=list(JobStatus), finished=[s for s in JobStatus if s.finished])


def _every_field(model: type[BaseModel], body: dict[str, Any]) -> dict[str, Any]:
    """``body`` with the fields a request's dump leaves out at their defaults (settings added
    later, :func:`service.schemas.settings.request_field`) put back: a form shows them all."""
    out = dict(body)
    for name, info in model.model_fields.items():
        annotation = info.annotation
        if isinstance(annotation, type) and issubclass(annotation, SettingsIn):
            out[name] = _every_field(annotation, out[name])
        elif name not in out:
            adapter: TypeAdapter[Any] = TypeAdapter(annotation)  # type: ignore[arg-type]
            out[name] = adapter.dump_python(info.default, mode="json")
    return out


def _fields(model: type[BaseModel], values: dict[str, Any], prefix: str) -> Any:
    declared = model.declared if issubclass(model, SettingsIn) else {}
    for name, info in model.model_fields.items():
        annotation = info.annotation
        if isinstance(annotation, type) and issubclass(annotation, SettingsIn):
            yield from _fields(annotation, values[name], f"{prefix}{name}.")
            continue
        setting = declared.get(name)
        value = values[name]
        own = _own(setting, info)
        if setting is not None and setting.count is not None:
            yield f"{prefix}{name}", _list_field(setting, info.description, value, own)
            continue
        bounds = {
            key: getattr(item, key)
            for item in info.metadata
            for key in ("gt", "ge", "lt", "le")
            if isinstance(item, annotated_types.BaseMetadata) and hasattr(item, key)
        }
        public = FieldPublic(description=info.description, default=value, **bounds, **own)
        yield f"{prefix}{name}", public


def _own(setting: Setting | None, info: FieldInfo) -> dict[str, Any]:
    """What a field takes, its choices, unit, help (of its setting) and whether it is
    required."""
    kind, choices = _kind(info.annotation)
    own: dict[str, Any] = {"kind": kind, "choices": choices, "required": info.is_required()}
    if setting is not None:
        own.update(unit=setting.unit or None, help=setting.help or setting.doc)
    return own


def _kind(annotation: Any) -> tuple[Kind, list[str] | None]:
    """The kind of a request field's type (and an enum's choices); ``TypeError`` for a type a
    form cannot take yet."""
    kind = _bare(annotation)
    if kind in (typing.Union, types.UnionType):
        kind = _bare(next(a for a in typing.get_args(annotation) if a is not type(None)))
    if isinstance(kind, type) and issubclass(kind, enum.Enum):
        return Kind.CHOICE, [member.value for member in kind]
    kinds = {bool: Kind.BOOLEAN, int: Kind.INTEGER, float: Kind.NUMBER, list: Kind.LIST,
             str: Kind.TEXT}  # fmt: skip
    if kind not in kinds:
        raise TypeError(f"no form control for a field of type {annotation!r}")
    return kinds[kind], None


def _bare(annotation: Any) -> Any:
    """``list`` of ``Annotated[list[float], …]``, ``str`` of ``Annotated[str, …]``."""
    while typing.get_origin(annotation) is typing.Annotated:
        annotation = typing.get_args(annotation)[0]
    return typing.get_origin(annotation) or annotation


def _list_field(
    setting: Setting, description: str | None, default: Any, own: dict[str, Any]
) -> FieldPublic:
    """A list-of-numbers setting: the request bounds of each value and the count."""
    bounds, count = setting.request, setting.count or annotated_types.Interval()
    sides: dict[str, Any] = {"gt": bounds.gt, "ge": bounds.ge, "lt": bounds.lt, "le": bounds.le}
    counts: dict[str, Any] = {"min_count": count.ge, "max_count": count.le}
    return FieldPublic(description=description, default=default, **sides, **counts, **own)
