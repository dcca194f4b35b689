"""Schemas of the genomes resource: rule sets evaluated by any job."""

from __future__ import annotations

from pydantic import BaseModel

import sim


class GenomePublic(BaseModel):
    job_id: str
    mode: sim.Mode
    genome: list[float]
    rendering: str
    success_rate: float
    mean_recovery: float
    recovery_unit: str
    generation: int


class GenomesPublic(BaseModel):
    data: list[GenomePublic]
    count: int
