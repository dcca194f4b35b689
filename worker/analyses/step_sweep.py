"""``step_sweep`` (paper Fig. 15, 16): success rate and mean recovery per step height (option
``step_heights``, at ``scenario.step_time``), for the rule set and for the non-adapting model."""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Literal

from pydantic import Field

from worker.analyses.spec import (
    Analysis,
    AnalysisResultBase,
    AnalysisSpec,
    baseline,
    common_fields,
    evaluate,
)

if TYPE_CHECKING:
    from worker.runners import LaneRunner


class StepSweepResult(AnalysisResultBase):
    """Per step height (at ``step_time``): the rule set's and the non-adapting model's figures."""

    kind: Literal["step_sweep"]
    step_heights: list[float] = Field(description="m, negative = down")
    step_time: float = Field(description="s")
    success_rate: list[float] = Field(description="% per step height")
    mean_recovery: list[float]
    baseline_success_rate: list[float] = Field(description="% per step height")
    baseline_mean_recovery: list[float]


def run(spec: AnalysisSpec, runner: LaneRunner) -> StepSweepResult:
    """Per step height: the rule set's figures and the non-adapting model's."""
    scenarios = [replace(spec.scenario, step_height=h) for h in spec.step_heights]
    runs = []
    for scenario in scenarios:
        runs += [(spec.genes, spec.problem(scenario=scenario)), baseline(spec, scenario)]
    evaluations = evaluate(runner, spec.grid, runs)
    rule, base = evaluations[0::2], evaluations[1::2]
    return StepSweepResult(
        **common_fields(spec),
        step_heights=list(spec.step_heights),
        step_time=spec.scenario.step_time,
        success_rate=[float(e.success_rate[0]) for e in rule],
        mean_recovery=[float(e.mean_recovery[0]) for e in rule],
        baseline_success_rate=[float(e.success_rate[0]) for e in base],
        baseline_mean_recovery=[float(e.mean_recovery[0]) for e in base],
    )


def batches(spec: AnalysisSpec) -> list[int]:
    """Lanes per runner batch of :func:`run`: two maps per step height."""
    return [spec.grid.size] * (2 * len(spec.step_heights))


ANALYSIS = Analysis(
    result=StepSweepResult,
    run=run,
    batches=batches,
)
