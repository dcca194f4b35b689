"""``GET /v1/genomes``: the best rule sets across jobs."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query

import sim
from service.api.deps import StoreDep
from service.schemas.genomes import GenomePublic, GenomesPublic
from worker.fitness import Criterion

router = APIRouter(prefix="/genomes", tags=["genomes"])


@router.get("", response_model=GenomesPublic)
def best_genomes(
    store: StoreDep,
    mode: sim.Mode | None = None,
    criterion: Criterion = Criterion.SUCCESS_RATE,
    limit: Annotated[int, Query(ge=1, le=100)] = 10,
) -> GenomesPublic:
    """The best rule sets evaluated by any job (of ``mode``), best first by ``criterion``."""
    found = store.best_genomes(mode=mode, criterion=criterion, limit=limit)
    data = [
        GenomePublic.model_validate(
            {
                **vars(g),
                "rendering": sim.genome.render(g.genome),
                "recovery_unit": sim.Mode(g.mode).recovery_unit,
            }
        )
        for g in found
    ]
    return GenomesPublic(data=data, count=len(data))
