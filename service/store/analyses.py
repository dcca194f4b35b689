"""Analyses: one job kind per analysis kind (:data:`KINDS`, from :data:`worker.analyses.ANALYSES`)
and their table: an analysis's mode and, once it succeeded, its result. An analysis is one step:
it has done it once it has a result."""

from __future__ import annotations

from typing import Any

from sqlalchemy import ColumnElement, case, exists, select, update
from sqlalchemy.orm import Session

from service.models import AnalysisRow, JobRow
from service.records import Detail
from service.store.kinds import JobKind, KindTable, Payload, Run
from worker.analyses import ANALYSES, AnalysisKind, AnalysisSpec
from worker.budget import analysis_budget


class AnalysisTable(KindTable):
    """The handler of the analyses of ``kind`` (payload: an :class:`AnalysisSpec` of it)."""

    row = AnalysisRow

    def __init__(self, kind: AnalysisKind) -> None:
        self.kind = kind

    def accepts(self, payload: Payload) -> bool:
        return type(payload) is AnalysisSpec and payload.kind == self.kind

    def create(self, tx: Session, job_id: str, payload: Payload) -> None:
        spec = AnalysisSpec.from_dict(payload.to_dict())
        tx.add(AnalysisRow(job_id=job_id, mode=str(spec.mode)))

    def details(self, tx: Session, job_ids: list[str]) -> dict[str, Detail]:
        rows = tx.scalars(
            select(AnalysisRow)
            .where(AnalysisRow.job_id.in_(job_ids))
            .execution_options(populate_existing=True)
        )
        return {row.job_id: _detail(row) for row in rows}

    def with_mode(self, mode: str) -> ColumnElement[bool]:
        return JobRow.id.in_(select(AnalysisRow.job_id).where(AnalysisRow.mode == mode))

    def progress(self, tx: Session, job_id: str) -> int:
        result = select(AnalysisRow.job_id).where(
            AnalysisRow.job_id == job_id, AnalysisRow.result.is_not(None)
        )
        return 0 if tx.scalar(result) is None else 1

    def done(self) -> ColumnElement[int]:
        result = exists().where(AnalysisRow.job_id == JobRow.id, AnalysisRow.result.is_not(None))
        return case((result, 1), else_=0)

    def succeed(self, tx: Session, job_id: str, result: dict[str, Any] | None) -> None:
        tx.execute(
            update(AnalysisRow)
            .where(AnalysisRow.job_id == job_id)
            .values(result=result)
            .execution_options(synchronize_session=False)
        )


def _detail(row: AnalysisRow) -> Detail:
    done = 0 if row.result is None else 1
    result = None if row.result is None else dict(row.result)
    return Detail(mode=row.mode, criterion=None, generations_total=1, generations_done=done,
                  result=result)  # fmt: skip


#: The analysis job kinds, one per analysis kind, in its order.
KINDS = tuple(
    JobKind(
        name=kind.value,
        payload=AnalysisSpec,
        table=AnalysisTable(kind),
        budget=analysis_budget,
        run=Run.ANALYSE,
    )
    for kind in ANALYSES
)
