"""Results of evolutions: checkpoints, generation records and the best genomes across jobs."""

from __future__ import annotations

from typing import TYPE_CHECKING

from sqlalchemy import select

from service.models import CheckpointRow, EvolutionRow, GenerationRow, GenomeRow, JobRow
from service.records import Generation, GenomeResult
from service.store.base import JobNotFoundError, StoreBase, is_job_id
from service.store.convert import generation_of, genome_of
from worker.fitness import Criterion

if TYPE_CHECKING:
    from worker.state import GAState


class ResultsMixin(StoreBase):
    """What the jobs produced."""

    def latest_checkpoint(self, job_id: str) -> GAState | None:
        """The job's GA state after its last recorded generation (None before the first)."""
        from worker.state import GAState  # NumPy: only for a checkpoint read

        if not is_job_id(job_id):
            return None
        with self._reading() as tx:
            text = tx.scalar(select(CheckpointRow.state).where(CheckpointRow.job_id == job_id))
        return None if text is None else GAState.from_json(text)

    def generations(self, job_id: str) -> list[Generation]:
        """The job's recorded generations in order (:class:`JobNotFoundError` for no such job)."""
        if not is_job_id(job_id):
            raise JobNotFoundError(job_id)
        with self._reading() as tx:
            settings = tx.scalar(select(JobRow.payload).where(JobRow.id == job_id))
            if settings is None:
                raise JobNotFoundError(job_id)
            rows = tx.scalars(
                select(GenerationRow)
                .where(GenerationRow.job_id == job_id)
                .order_by(GenerationRow.generation)
            )
            return [generation_of(row, settings) for row in rows]

    def best_genomes(
        self, *, mode: str | None = None, criterion: Criterion | str, limit: int = 10
    ) -> list[GenomeResult]:
        """The best rule sets evaluated by any job (of ``mode``), best first by ``criterion``
        (by the figures each job ranked them by: a terrain set's aggregate)."""
        success, recovery = GenomeRow.success_rate, GenomeRow.mean_recovery
        order = (
            (success.desc(), recovery.asc())
            if Criterion(criterion) == Criterion.SUCCESS_RATE
            else (recovery.asc(), success.desc())
        )
        query = (
            select(GenomeRow, EvolutionRow.mode, JobRow.payload)
            .join(EvolutionRow, EvolutionRow.job_id == GenomeRow.job_id)
            .join(JobRow, JobRow.id == GenomeRow.job_id)
        )
        if mode is not None:
            query = query.where(EvolutionRow.mode == mode)
        query = query.order_by(*order, GenomeRow.pk).limit(limit)
        with self._reading() as tx:
            return [
                genome_of(row, row_mode, settings) for row, row_mode, settings in tx.execute(query)
            ]
