"""``ablation`` (paper Fig. 12): the rule set with both halves, angle only, stiffness only and
neither (``adapt`` both/angle/stiffness/none) over the grid."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import Field

import sim
from worker.analyses.spec import (
    Analysis,
    AnalysisResultBase,
    AnalysisSpec,
    common_fields,
    evaluate,
    map_fields,
)
from worker.results import BoolMap, FloatMap, Result

if TYPE_CHECKING:
    from worker.runners import LaneRunner

ABLATION_VARIANTS = (sim.Adapt.BOTH, sim.Adapt.ANGLE, sim.Adapt.STIFFNESS, sim.Adapt.NONE)


class AblationVariant(Result):
    """The rule set with only some of its halves (``adapt``) over the grid."""

    adapt: sim.Adapt
    success: BoolMap
    recovery: FloatMap
    success_rate: float = Field(description="%")
    mean_recovery: float


class AblationResult(AnalysisResultBase):
    """One variant per ``adapt``: both halves, angle only, stiffness only, none."""

    kind: Literal["ablation"]
    variants: list[AblationVariant]


def run(spec: AnalysisSpec, runner: LaneRunner) -> AblationResult:
    """One variant per ``adapt`` of :data:`ABLATION_VARIANTS`; ``none`` is the non-adapting
    model."""
    runs = [(spec.genes, spec.problem(adapt=adapt)) for adapt in ABLATION_VARIANTS]
    evaluations = evaluate(runner, spec.grid, runs)
    variants = [
        AblationVariant(adapt=adapt, **map_fields(evaluation))
        for adapt, evaluation in zip(ABLATION_VARIANTS, evaluations, strict=True)
    ]
    return AblationResult(**common_fields(spec), variants=variants)


def batches(spec: AnalysisSpec) -> list[int]:
    """Lanes per runner batch of :func:`run`: one map per variant."""
    return [spec.grid.size] * len(ABLATION_VARIANTS)


ANALYSIS = Analysis(
    result=AblationResult,
    run=run,
    batches=batches,
)
