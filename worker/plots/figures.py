"""The figure of each analysis kind, by its result model: the one place that joins a kind
(:mod:`worker.analyses`, which imports nothing of :mod:`worker.plots`) to the function that
draws it. A kind without an entry has no figure (:func:`analysis_figure` refuses it)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from matplotlib.figure import Figure

from worker.analyses.ablation import AblationResult
from worker.analyses.spec import AnalysisResultBase
from worker.analyses.stability_map import StabilityMapResult
from worker.analyses.step_sweep import StepSweepResult
from worker.analyses.trajectory import TrajectoryResult
from worker.plots.curves import step_sweep_figure
from worker.plots.maps import ablation_figure, stability_map_figure
from worker.plots.trajectories import trajectory_figure

#: Each analysis kind's figure: its result model -> the function that draws such a result.
ANALYSIS_FIGURES: dict[type[AnalysisResultBase], Callable[[Any], Figure]] = {
    StabilityMapResult: stability_map_figure,
    StepSweepResult: step_sweep_figure,
    AblationResult: ablation_figure,
    TrajectoryResult: trajectory_figure,
}


def analysis_figure(result: AnalysisResultBase) -> Figure:
    """The figure of an analysis result (its kind's, :data:`ANALYSIS_FIGURES`); ValueError
    for a kind that has none."""
    draw = ANALYSIS_FIGURES.get(type(result))
    if draw is None:
        raise ValueError(f"analysis kind {result.kind!r} has no figure")
    return draw(result)
