"""Schema of ``GET /v1/defaults``: a job request's defaults and every field's bounds, derived
from the request models (and so from the settings' one declaration, :mod:`sim.settings`); and
the statuses' words (:mod:`service.choices`), so that the dashboard copies none of them."""

from __future__ import annotations

import functools
from typing import Any

import annotated_types
from pydantic import BaseModel, Field, TypeAdapter

from service.choices import JobStatus
from service.schemas.jobs import JobCreate
from service.schemas.settings import SettingsIn
from sim.settings import Setting, settings_of
from worker.settings import EvolutionSettings


class FieldPublic(BaseModel):
    """One request field: its meaning and unit, default and bounds (null: unbounded); for a
    list of numbers (e.g. ``scenario.step_heights``) the bounds of each value and how many
    values it takes."""

    description: str | None
    default: int | float | list[float] | None = None
    gt: int | float | None = None
    ge: int | float | None = None
    lt: int | float | None = None
    le: int | float | None = None
    min_count: int | None = None
    max_count: int | None = None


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
        description="every number (or list of numbers) field of JobCreate by its dotted path, "
        "e.g. grid.angles.min"
    )
    statuses: StatusesPublic = Field(description="the words of a job's and a study's status")


@functools.cache
def job_defaults() -> DefaultsPublic:
    """The defaults and bounds of a job request (derived from the declarations once)."""
    settings = EvolutionSettings()
    required = {"mode": settings.mode, "criterion": settings.criterion}
    job = JobCreate.model_validate({**required, "generations": settings.generations})
    body = _every_field(type(job), job.model_dump(mode="json"))
    return DefaultsPublic(job=job, fields=dict(_fields(type(job), body, "")), statuses=_statuses())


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
    declared = settings_of(model.settings_class) if issubclass(model, SettingsIn) else {}
    for name, info in model.model_fields.items():
        annotation = info.annotation
        if isinstance(annotation, type) and issubclass(annotation, SettingsIn):
            yield from _fields(annotation, values[name], f"{prefix}{name}.")
            continue
        setting = declared.get(name, (None, None))[1]
        value = values[name]
        if setting is not None and setting.count is not None:
            yield f"{prefix}{name}", _list_field(setting, info.description, value)
            continue
        bounds = {
            key: getattr(item, key)
            for item in info.metadata
            for key in ("gt", "ge", "lt", "le")
            if isinstance(item, annotated_types.BaseMetadata) and hasattr(item, key)
        }
        if bounds or isinstance(value, int | float):
            public = FieldPublic(description=info.description, default=value, **bounds)
            yield f"{prefix}{name}", public


def _list_field(setting: Setting, description: str | None, default: Any) -> FieldPublic:
    """A list-of-numbers setting: the request bounds of each value and the count."""
    bounds, count = setting.request, setting.count or annotated_types.Interval()
    sides: dict[str, Any] = {"gt": bounds.gt, "ge": bounds.ge, "lt": bounds.lt, "le": bounds.le}
    counts: dict[str, Any] = {"min_count": count.ge, "max_count": count.le}
    return FieldPublic(description=description, default=default, **sides, **counts)
