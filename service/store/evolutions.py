"""Evolutions: the ``evolution`` job kind (:data:`KIND`), its table (mode, criterion, progress,
best so far, the map of the final best) and what an evolution records per generation, in one
transaction: its statistics, checkpoint and genomes."""

from __future__ import annotations

from datetime import timedelta
from typing import TYPE_CHECKING, Any

from sqlalchemy import ColumnElement, Executable, select, update
from sqlalchemy.orm import Session

from service.models import CheckpointRow, EvolutionRow, GenerationRow, GenomeRow, JobRow
from service.records import EVOLUTION, BestSoFar, Claim, Detail
from service.store.base import LeaseLostError, StoreBase, fenced, rowcount
from service.store.kinds import JobKind, KindTable, Payload, Run
from worker.budget import evolution_budget
from worker.results import terrain_figures
from worker.settings import EvolutionSettings

if TYPE_CHECKING:
    from worker.state import GAState  # NumPy: not for an API at idle


class EvolutionTable(KindTable):
    """The handler of the ``evolution`` kind (payload: :class:`EvolutionSettings`)."""

    row = EvolutionRow

    def accepts(self, payload: Payload) -> bool:
        return type(payload) is EvolutionSettings

    def create(self, tx: Session, job_id: str, payload: Payload) -> None:
        if isinstance(payload, EvolutionSettings):  # (no JSON round trip: a study makes many)
            settings = payload
        else:
            settings = EvolutionSettings.from_dict(payload.to_dict())
        tx.add(
            EvolutionRow(
                job_id=job_id,
                mode=str(settings.mode),
                criterion=str(settings.criterion),
                generations_total=settings.generations,
                generations_done=0,
            )
        )

    def details(self, tx: Session, job_ids: list[str]) -> dict[str, Detail]:
        rows = tx.scalars(
            select(EvolutionRow)
            .where(EvolutionRow.job_id.in_(job_ids))
            .execution_options(populate_existing=True)
        )
        return {row.job_id: _detail(row) for row in rows}

    def with_mode(self, mode: str) -> ColumnElement[bool]:
        return JobRow.id.in_(select(EvolutionRow.job_id).where(EvolutionRow.mode == mode))

    def progress(self, tx: Session, job_id: str) -> int:
        done = tx.scalar(select(EvolutionRow.generations_done).where(EvolutionRow.job_id == job_id))
        return int(done or 0)

    def done(self) -> ColumnElement[int]:
        done = select(EvolutionRow.generations_done).where(EvolutionRow.job_id == JobRow.id)
        return done.scalar_subquery()

    def succeed(self, tx: Session, job_id: str, result: dict[str, Any] | None) -> None:
        tx.execute(
            update(EvolutionRow)
            .where(EvolutionRow.job_id == job_id)
            .values(result=result)
            .execution_options(synchronize_session=False)
        )


def _detail(row: EvolutionRow) -> Detail:
    best = None
    if row.best_genome is not None:
        assert row.best_success_rate is not None and row.best_mean_recovery is not None
        assert row.best_generation is not None
        best = BestSoFar(
            genome=list(row.best_genome),
            success_rate=row.best_success_rate,
            mean_recovery=row.best_mean_recovery,
            generation=row.best_generation,
        )
    return Detail(
        mode=row.mode,
        criterion=row.criterion,
        generations_total=row.generations_total,
        generations_done=row.generations_done,
        best=best,
        result=None if row.result is None else dict(row.result),
    )


#: The evolution job kind: the GA evolving rule sets, generation by generation.
KIND = JobKind(
    name=EVOLUTION,
    payload=EvolutionSettings,
    table=EvolutionTable(),
    budget=evolution_budget,
    run=Run.EVOLVE,
)


class EvolutionsMixin(StoreBase):
    """What a worker writes while it evolves a claimed job."""

    def record_generation(
        self,
        claim: Claim,
        settings: EvolutionSettings,
        state: GAState,
        lease_seconds: float,
        *,
        seconds: float | None = None,
        lanes: int | None = None,
    ) -> bool:
        """Store the generation ``state`` just evaluated — its statistics, checkpoint and
        genomes, with its wall time (``seconds``) and the lanes it evaluated (``lanes``) as the
        worker measured them (None: not measured) — in one transaction, and extend the lease.
        Returns whether cancellation was requested. Raises :class:`LeaseLostError` when the
        claim is not current or the state does not follow the job's last recorded generation.
        """
        if state.best is None or state.fitness is None or state.evaluated is None:
            raise ValueError("the state has no evaluated generation")
        stats, best = state.history[-1], state.best
        lost = LeaseLostError(f"job {claim.job.id}: attempt {claim.attempt} cannot record")
        with self._writing() as tx:
            now = self._now(tx)
            lease = now + timedelta(seconds=lease_seconds)
            held = tx.execute(
                fenced(claim)
                .values(lease_expires_at=lease, updated_at=now)
                .execution_options(synchronize_session=False)
            )
            if rowcount(held) != 1:
                raise lost
            moved = tx.execute(
                update(EvolutionRow)
                .where(
                    EvolutionRow.job_id == claim.job.id,
                    EvolutionRow.generations_done == state.generation - 1,
                )
                .values(
                    generations_done=state.generation,
                    best_genome=best.genome.tolist(),
                    best_success_rate=best.success_rate,
                    best_mean_recovery=best.mean_recovery,
                    best_generation=best.generation,
                )
                .execution_options(synchronize_session=False)
            )
            if rowcount(moved) != 1:
                raise lost  # (the transaction is rolled back: the lease is not extended)
            tx.add(
                GenerationRow(
                    job_id=claim.job.id,
                    attempt=claim.attempt,
                    created_at=now,
                    seconds=seconds,
                    lanes=lanes,
                    **stats.to_dict(),
                )
            )
            tx.merge(
                CheckpointRow(
                    job_id=claim.job.id,
                    generation=state.generation,
                    state=state.to_json(),
                    created_at=now,
                )
            )
            self._add_genomes(tx, claim.job.id, state, stats.generation, settings.scenario.terrains)
            cancel = tx.scalar(select(JobRow.cancel_requested).where(JobRow.id == claim.job.id))
            return bool(cancel)

    def _add_genomes(
        self, tx: Session, job_id: str, state: GAState, generation: int, terrains: tuple[float, ...]
    ) -> None:
        """The generation's distinct genomes not yet stored, with their figures over and per
        terrain (``terrains``: the job's step heights, m)."""
        assert state.evaluated is not None and state.fitness is not None
        fitness = state.fitness
        per_success, per_recovery = fitness.per_terrain()
        rows: dict[str, dict[str, Any]] = {}
        for i, (genome, success, recovery) in enumerate(
            zip(state.evaluated, fitness.success_rate, fitness.mean_recovery, strict=True)
        ):
            key = (genome + 0.0).tobytes().hex()
            figures = terrain_figures(terrains, per_success[i], per_recovery[i])
            rows.setdefault(
                key,
                {
                    "job_id": job_id,
                    "key": key,
                    "genome": genome.tolist(),
                    "success_rate": float(success),
                    "mean_recovery": float(recovery),
                    "generation": generation,
                    "terrains": [t.model_dump(mode="json") for t in figures],
                },
            )
        tx.execute(_insert_new(self.engine.dialect.name, list(rows.values())))


#: The columns of a stored genome's unique index (a job's genome by its key).
_GENOME_KEY = ["job_id", "key"]


def _insert_new(dialect: str, rows: list[dict[str, Any]]) -> Executable:
    """The INSERT of genome ``rows`` that skips those already stored (the dialect's own ON
    CONFLICT). Imported here: on PostgreSQL the engine has loaded its dialect already, and a
    process that stores no generation (the API) or runs on SQLite need not load PostgreSQL's
    package, which imports the modules of all its drivers."""
    if dialect == "postgresql":
        from sqlalchemy.dialects.postgresql import insert as pg_insert

        return pg_insert(GenomeRow).values(rows).on_conflict_do_nothing(index_elements=_GENOME_KEY)
    from sqlalchemy.dialects.sqlite import insert as sqlite_insert

    return sqlite_insert(GenomeRow).values(rows).on_conflict_do_nothing(index_elements=_GENOME_KEY)
