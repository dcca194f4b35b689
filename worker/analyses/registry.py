"""The one registry of the analysis kinds: each kind's module (its ``ANALYSIS``, an
:class:`~worker.analyses.spec.Analysis`, and its result model), beside its name in
:class:`worker.analyses.AnalysisKind`. The runs, budgets, figures, the spec's options and the
service's job kinds read :data:`ANALYSES`; the service's responses and stored results parse
with :data:`AnalysisResult`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any

from pydantic import ConfigDict, Field, TypeAdapter

from worker.analyses import AnalysisKind, ablation, stability_map, step_sweep, trajectory
from worker.analyses.ablation import AblationResult
from worker.analyses.spec import Analysis, AnalysisSpec
from worker.analyses.stability_map import StabilityMapResult
from worker.analyses.step_sweep import StepSweepResult
from worker.analyses.trajectory import TrajectoryResult

if TYPE_CHECKING:
    from worker.runners import LaneRunner

#: The result of one analysis, by its ``kind``.
AnalysisResult = Annotated[
    StabilityMapResult | StepSweepResult | AblationResult | TrajectoryResult,
    Field(discriminator="kind"),
]
#: Parses and dumps :data:`AnalysisResult` (e.g. ``ANALYSIS_RESULT.validate_python(stored)``).
ANALYSIS_RESULT: TypeAdapter[AnalysisResult] = TypeAdapter(
    AnalysisResult, config=ConfigDict(defer_build=True)
)

#: Every analysis kind, declared once in its module: one entry per :class:`AnalysisKind`, in
#: its order.
ANALYSES: dict[AnalysisKind, Analysis[Any]] = {
    module.ANALYSIS.kind: module.ANALYSIS
    for module in (stability_map, step_sweep, ablation, trajectory)
}


def analysis_result(data: Any) -> AnalysisResult:
    """``data`` (a stored or written result, or a model) as its typed result; pydantic's
    ValidationError (a ValueError) when it is not one."""
    return ANALYSIS_RESULT.validate_python(data)


def run_analysis(spec: AnalysisSpec, runner: LaneRunner) -> AnalysisResult:
    """Run ``spec``; its result (see :mod:`worker.analyses`)."""
    result: AnalysisResult = ANALYSES[spec.kind].run(spec, runner)
    return result
