"""Rows → records: the store's return values are frozen records, never ORM objects."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from sqlalchemy import inspect

from service.models import AttemptRow, Base, GenerationRow, GenomeRow, JobRow
from service.records import Attempt, Detail, Generation, GenomeResult, Job
from worker.results import TerrainFigures, single_terrain
from worker.settings import EvolutionSettings


def columns(row: Base) -> dict[str, Any]:
    """The values of ``row``'s mapped columns, by attribute name (what a record whose fields
    are named as the columns reads, with what it derives from them)."""
    return {c.key: getattr(row, c.key) for c in inspect(row).mapper.column_attrs}


def job_of(row: JobRow, attempts: Sequence[AttemptRow], detail: Detail) -> Job:
    """The record of the queue's row ``row``, its attempts and its kind's ``detail``."""
    return Job(
        id=row.id,
        kind=row.kind,
        name=row.name,
        status=row.status,
        priority=row.priority,
        settings=dict(row.payload),
        cancel_requested=row.cancel_requested,
        error=row.error,
        created_at=row.created_at,
        started_at=row.started_at,
        finished_at=row.finished_at,
        updated_at=row.updated_at,
        attempts=tuple(Attempt.model_validate(a) for a in attempts),
        detail=detail,
        study_id=row.study_id,
        variant=None if row.variant is None else dict(row.variant),
        variant_index=row.variant_index,
        submitted_by=row.submitted_by,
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
    terrains = terrains_of(row.terrains, settings, row.success_rate, row.mean_recovery)
    return GenomeResult(
        job_id=row.job_id,
        mode=mode,
        genome=list(row.genome),
        success_rate=row.success_rate,
        mean_recovery=row.mean_recovery,
        generation=row.generation,
        terrains=tuple(terrains),
    )
