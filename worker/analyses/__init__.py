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
:class:`~worker.analyses.spec.Analysis`). A kind is registered by its name in
:class:`AnalysisKind` (here) and its module in :mod:`worker.analyses.registry` (its result
model in :data:`AnalysisResult`, its ``ANALYSIS`` in :data:`ANALYSES`). The
service makes one job kind of each (:mod:`service.store.analyses`) and its request's option
rules follow the options (:mod:`service.schemas.analyses`).

Importing this package defines :class:`AnalysisKind` only (the CLI's options need no more);
every other name is imported from its module when first used (PEP 562).
"""

from __future__ import annotations

from enum import StrEnum
from typing import TYPE_CHECKING

from sim.lazy import lazy_names


class AnalysisKind(StrEnum):
    """What an analysis computes (see :mod:`worker.analyses`)."""

    STABILITY_MAP = "stability_map"
    STEP_SWEEP = "step_sweep"
    ABLATION = "ablation"
    TRAJECTORY = "trajectory"


if TYPE_CHECKING:
    from worker.analyses.ablation import AblationResult, AblationVariant
    from worker.analyses.registry import (
        ANALYSES,
        ANALYSIS_RESULT,
        AnalysisResult,
        analysis_result,
        run_analysis,
    )
    from worker.analyses.spec import (
        NON_ADAPTING,
        Analysis,
        AnalysisResultBase,
        AnalysisSpec,
        GridValues,
        analysed_scenario,
    )
    from worker.analyses.stability_map import StabilityMapResult
    from worker.analyses.step_sweep import StepSweepResult
    from worker.analyses.trajectory import TrajectoryResult, TrajectoryRun

#: The names imported from their modules when first used: module -> names.
_MODULES = {
    "worker.analyses.registry": (
        "ANALYSES", "ANALYSIS_RESULT", "AnalysisResult", "analysis_result", "run_analysis",
    ),
    "worker.analyses.spec": (
        "NON_ADAPTING", "Analysis", "AnalysisResultBase", "AnalysisSpec", "GridValues",
        "analysed_scenario",
    ),
    "worker.analyses.ablation": ("AblationResult", "AblationVariant"),
    "worker.analyses.stability_map": ("StabilityMapResult",),
    "worker.analyses.step_sweep": ("StepSweepResult",),
    "worker.analyses.trajectory": ("TrajectoryResult", "TrajectoryRun"),
}  # fmt: skip
#: name -> the module that defines it.
LAZY_NAMES = {name: module for module, names in _MODULES.items() for name in names}

if not TYPE_CHECKING:  # hidden from mypy, which would otherwise type every unknown name
    __getattr__, __dir__ = lazy_names(__name__, LAZY_NAMES)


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
