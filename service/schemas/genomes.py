"""Schemas of the genomes resource: rule sets evaluated by any job."""

from __future__ import annotations

from pydantic import Field

import sim
from service.schemas.common import PublicModel
from worker.results import TerrainFigures


class GenomePublic(PublicModel):
    job_id: str
    mode: sim.Mode
    genome: list[float]
    rendering: str
    success_rate: float
    mean_recovery: float
    recovery_unit: str
    generation: int
    terrains: list[TerrainFigures] = Field(
        description="per step height of the job's terrain set (one entry for a single "
        "terrain); success_rate and mean_recovery are their aggregate"
    )


class GenomesPublic(PublicModel):
    data: list[GenomePublic]
    count: int
