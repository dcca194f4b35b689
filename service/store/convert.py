"""Rows → records: the store's return values are frozen records, never ORM objects."""

from __future__ import annotations

from collections.abc import Sequence

from service.models import AttemptRow, GenerationRow, GenomeRow, JobRow
from service.records import Attempt, Detail, Generation, GenomeResult, Job


def attempt_of(row: AttemptRow) -> Attempt:
    return Attempt(
        number=row.number,
        worker_id=row.worker_id,
        outcome=row.outcome,
        started_at=row.started_at,
        ended_at=row.ended_at,
        start_generation=row.start_generation,
        end_generation=row.end_generation,
        error=row.error,
    )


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
        attempts=tuple(attempt_of(a) for a in attempts),
        detail=detail,
    )


def generation_of(row: GenerationRow) -> Generation:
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
        created_at=row.created_at,
    )


def genome_of(row: GenomeRow, mode: str) -> GenomeResult:
    return GenomeResult(
        job_id=row.job_id,
        mode=mode,
        genome=list(row.genome),
        success_rate=row.success_rate,
        mean_recovery=row.mean_recovery,
        generation=row.generation,
    )
