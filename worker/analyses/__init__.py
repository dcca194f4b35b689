"""Analyses of one rule set: the figures of the paper, computed by the kernel.

| kind            | paper figure       | what it computes                                          |
|-----------------|--------------------|-----------------------------------------------------------|
| ``stability_map`` | Fig. 2, 10       | per start: success, recovery, final α and k; the          |
|                 |                    | non-adapting model's success on the same grid (J curve)   |
| ``step_sweep``  | Fig. 15, 16        | success rate and mean recovery per step height, for the   |
|                 |                    | rule set and for the non-adapting model                   |
| ``ablation``    | Fig. 12            | the rule set with both halves, angle only, stiffness      |
|                 |                    | only and neither (``adapt`` both/angle/stiffness/none)    |
| ``trajectory``  | Fig. 9, 13, 14, 17 | α and k after every apex and the body path for chosen     |
|                 |                    | starts (offline: all episodes, one after the other)       |

An analysis is an :class:`AnalysisSpec` (:mod:`worker.analyses.spec`, with what every kind
shares); :func:`run_analysis` runs it and returns its typed result (:data:`AnalysisResult`; its
JSON, ``model_dump(mode="json")``, is what the service stores and serves, and
:func:`analysis_result` parses it back).

Each kind is one module (:mod:`~worker.analyses.stability_map`,
:mod:`~worker.analyses.step_sweep`, :mod:`~worker.analyses.ablation`,
:mod:`~worker.analyses.trajectory`): its result model, its run, its work budget (the lanes of its
runner batches), its figure and the spec options only it takes, declared as its ``ANALYSIS`` (an
:class:`~worker.analyses.spec.Analysis`). This module is the one place they are registered: the
kind's name in :class:`AnalysisKind`, its result model in :data:`AnalysisResult` and its
``ANALYSIS`` in :data:`ANALYSES`. The service makes one job kind of each
(:mod:`service.store.analyses`) and its request's option rules follow the options
(:mod:`service.schemas.analyses`).
"""

from __future__ import annotations

from enum import StrEnum
from typing import TYPE_CHECKING, Annotated, Any

from pydantic import Field, TypeAdapter

if TYPE_CHECKING:
    from worker.runners import LaneRunner


class AnalysisKind(StrEnum):
    """What an analysis computes (see :mod:`worker.analyses`)."""

    STABILITY_MAP = "stability_map"
    STEP_SWEEP = "step_sweep"
    ABLATION = "ablation"
    TRAJECTORY = "trajectory"


# The kinds' modules name their kind with AnalysisKind (above), so they are imported after it.
from worker.analyses import ablation, stability_map, step_sweep, trajectory  # noqa: E402
from worker.analyses.ablation import AblationResult, AblationVariant  # noqa: E402
from worker.analyses.spec import (  # noqa: E402
    NON_ADAPTING,
    Analysis,
    AnalysisResultBase,
    AnalysisSpec,
    GridValues,
    analysed_scenario,
)
from worker.analyses.stability_map import StabilityMapResult  # noqa: E402
from worker.analyses.step_sweep import StepSweepResult  # noqa: E402
from worker.analyses.trajectory import TrajectoryResult, TrajectoryRun  # noqa: E402

__all__ = [
    "ANALYSES",
    "ANALYSIS_RESULT",
    "NON_ADAPTING",
    "AblationResult",
    "AblationVariant",
    "Analysis",
    "AnalysisKind",
    "AnalysisResult",
    "AnalysisResultBase",
    "AnalysisSpec",
    "GridValues",
    "StabilityMapResult",
    "StepSweepResult",
    "TrajectoryResult",
    "TrajectoryRun",
    "analysed_scenario",
    "analysis_result",
    "run_analysis",
]

#: The result of one analysis, by its ``kind``.
AnalysisResult = Annotated[
    StabilityMapResult | StepSweepResult | AblationResult | TrajectoryResult,
    Field(discriminator="kind"),
]
#: Parses and dumps :data:`AnalysisResult` (e.g. ``ANALYSIS_RESULT.validate_python(stored)``).
ANALYSIS_RESULT: TypeAdapter[AnalysisResult] = TypeAdapter(AnalysisResult)

#: Every analysis kind, declared once in its module: the one registry the runs, budgets,
#: figures, the spec's options and the service's job kinds read (one entry per
#: :class:`AnalysisKind`, in its order).
ANALYSES: dict[AnalysisKind, Analysis[Any]] = {
    module.ANALYSIS.kind: module.ANALYSIS
    for module in (stability_map, step_sweep, ablation, trajectory)
}


def analysis_result(data: Any) -> AnalysisResult:
    """``data`` (a stored or written result, or a model) as its typed result; pydantic's
    ValidationError (a ValueError) when it is not one."""
    return ANALYSIS_RESULT.validate_python(data)


def run_analysis(spec: AnalysisSpec, runner: LaneRunner) -> AnalysisResult:
    """Run ``spec``; its result (see the module docstring)."""
    result: AnalysisResult = ANALYSES[spec.kind].run(spec, runner)
    return result
