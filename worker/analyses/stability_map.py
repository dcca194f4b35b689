"""``stability_map`` (paper Fig. 2, 10): per start, success, recovery, final α and k; the
non-adapting model's success on the same grid (the J curve)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import Field

import sim
from worker.analyses.spec import (
    Analysis,
    AnalysisResultBase,
    AnalysisSpec,
    baseline,
    common_fields,
    evaluate,
    map_fields,
)
from worker.results import BoolMap, FloatMap

if TYPE_CHECKING:
    from worker.runners import LaneRunner


class StabilityMapResult(AnalysisResultBase):
    """Per start: success, recovery, final α and k; the non-adapting model on the same grid."""

    kind: Literal["stability_map"]
    success: BoolMap
    recovery: FloatMap
    success_rate: float = Field(description="%")
    mean_recovery: float
    final_alpha: FloatMap = Field(description="deg")
    final_k: FloatMap = Field(description="N/m")
    baseline_success: BoolMap = Field(description="the non-adapting model's success (the J)")
    baseline_success_rate: float = Field(description="%")
    baseline_mean_recovery: float


def run(spec: AnalysisSpec, runner: LaneRunner) -> StabilityMapResult:
    """The rule set's map and the non-adapting model's on the same grid."""
    runs = [(spec.genes, spec.problem())]
    if spec.genome is not None:
        runs.append(baseline(spec))
    evaluations = evaluate(runner, spec.grid, runs)
    rule, base_evaluation = evaluations[0], evaluations[-1]
    base = map_fields(base_evaluation)
    return StabilityMapResult(
        **common_fields(spec),
        **map_fields(rule),
        final_alpha=rule.alpha[0].tolist(),
        final_k=rule.k[0].tolist(),
        baseline_success=base["success"],
        baseline_success_rate=base["success_rate"],
        baseline_mean_recovery=base["mean_recovery"],
    )


def map_batches(grid: sim.Grid, adapting: bool) -> list[int]:
    """The runner batches of a stability map: the rule set over the grid and, for an adapting
    one, the non-adapting model over the same grid (lanes per batch)."""
    return [grid.size, grid.size] if adapting else [grid.size]


def batches(spec: AnalysisSpec) -> list[int]:
    """Lanes per runner batch of :func:`run`."""
    return map_batches(spec.grid, spec.genome is not None)


ANALYSIS = Analysis(
    result=StabilityMapResult,
    run=run,
    batches=batches,
)
