"""Rows → records: the store's return values are frozen records, never ORM objects."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields
from typing import TYPE_CHECKING, Any, TypeVar

from pydantic import BaseModel

from service.models import AttemptRow, GenerationRow, GenomeRow, JobRow
from service.records import Attempt, Detail, Generation, GenomeResult, Job
from worker.results import TerrainFigures, single_terrain
from worker.settings import EvolutionSettings

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

#: A record type: a dataclass or a pydantic model.
R = TypeVar("R", bound="DataclassInstance | BaseModel")


def record_of(cls: type[R], row: object, **derived: Any) -> R:
    """The record ``cls`` (a dataclass or a pydantic model) of a row: each of its fields the
    row's attribute of the same name, but those ``derived`` gives (what the record makes of
    the row's columns, or holds besides them)."""
    names = cls.model_fields if issubclass(cls, BaseModel) else [f.name for f in fields(cls)]
    return cls(**{name: getattr(row, name) for name in names if name not in derived}, **derived)


def job_of(row: JobRow, attempts: Sequence[AttemptRow], detail: Detail) -> Job:
    """The record of the queue's row ``row``, its attempts and its kind's ``detail``."""
    return record_of(
        Job,
        row,
        settings=dict(row.payload),
        attempts=tuple(Attempt.model_validate(a) for a in attempts),
        detail=detail,
        variant=None if row.variant is None else dict(row.variant),
    )


def terrains_of(
    stored: list[dict[str, float]] | None, settings: dict[str, Any], success: float, recovery: float
) -> list[TerrainFigures]:
    """A row's per-terrain figures: as stored, or for a row from before terrain sets (NULL) the
    one terrain of its job's scenario with the row's figures (``single_terrain``)."""
    if stored is not None:
        return [TerrainFigures.model_validate(t) for t in stored]
    scenario = EvolutionSettings.from_dict(settings).scenario
    return single_terrain(scenario, success, recovery)


def generation_of(row: GenerationRow, settings: dict[str, Any]) -> Generation:
    """The record of a generation row of the job whose settings are ``settings``."""
    return Generation(
        generation=row.generation,
        attempt=row.attempt,
        best_genome=list(row.best_genome),
        best_success_rate=row.best_success_rate,
        best_mean_recovery=row.best_mean_recovery,
        mean_success_rate=row.mean_success_rate,
        median_success_rate=row.median_success_rate,
        mean_mean_recovery=row.mean_mean_recovery,
        median_mean_recovery=row.median_mean_recovery,
        terrains=terrains_of(row.terrains, settings, row.best_success_rate, row.best_mean_recovery),
        created_at=row.created_at,
    )


def genome_of(row: GenomeRow, mode: str, settings: dict[str, Any]) -> GenomeResult:
    """The record of a genome row of a job of ``mode`` whose settings are ``settings``."""
    terrains = tuple(terrains_of(row.terrains, settings, row.success_rate, row.mean_recovery))
    return record_of(GenomeResult, row, mode=mode, genome=list(row.genome), terrains=terrains)
