"""Figures of rule-set analyses and evolution runs, drawn from typed results
(:mod:`worker.analyses`, :mod:`worker.results`) and rendered to PNG or SVG bytes.

Every figure is 9 × 6 in at 100 dpi (a PNG is exactly 900 × 600 px), built without pyplot so
that figures can be drawn in threads. Axes everywhere: attack angle α in degrees, leg stiffness
k in kN/m, step height and body position in metres, recovery in seconds (online) or episodes
(offline; the result's ``recovery_unit``).

Modules, one per family of figures: :mod:`~worker.plots.maps` (stability map, ablation),
:mod:`~worker.plots.curves` (step sweep, fitness per generation),
:mod:`~worker.plots.trajectories` (α–k and body paths), :mod:`~worker.plots.studies` (a
study's runs by group); :mod:`~worker.plots.common` holds the
size, colours and helpers they share.

Importing this package loads no Matplotlib: :class:`PlotFormat` is declared here, the ``*_plot``
functions import the drawing modules when called, and the figure builders and constants of the
modules are imported on first use (PEP 562). So the API process loads Matplotlib only for its
first figure request.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from enum import StrEnum
from typing import TYPE_CHECKING

from sim.params import RecoveryUnit
from worker.analyses import ANALYSES, AnalysisResult, StepSweepResult
from worker.fitness import Criterion
from worker.replicates import GroupRuns
from worker.results import GenerationStats

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from worker.plots.common import (
        BASELINE_EDGE_COLOR,
        DPI,
        FAILED_COLOR,
        FIGSIZE,
        HEIGHT_PX,
        STABLE_COLOR,
        UNSTABLE_COLOR,
        WIDTH_PX,
        new_figure,
        render,
    )
    from worker.plots.curves import fitness_figure, step_sweep_figure, step_sweeps_figure
    from worker.plots.maps import ablation_figure, stability_map_figure
    from worker.plots.studies import study_boxes_figure, study_curves_figure
    from worker.plots.trajectories import trajectory_figure


class PlotFormat(StrEnum):
    """Output formats of :func:`render`."""

    PNG = "png"
    SVG = "svg"


#: The names of the drawing modules, imported (with Matplotlib) when first used: module -> names.
_DRAWING = {
    "worker.plots.common": (
        "BASELINE_EDGE_COLOR", "DPI", "FAILED_COLOR", "FIGSIZE", "HEIGHT_PX", "STABLE_COLOR",
        "UNSTABLE_COLOR", "WIDTH_PX", "new_figure", "render",
    ),
    "worker.plots.curves": ("fitness_figure", "step_sweep_figure", "step_sweeps_figure"),
    "worker.plots.maps": ("ablation_figure", "stability_map_figure"),
    "worker.plots.studies": ("study_boxes_figure", "study_curves_figure"),
    "worker.plots.trajectories": ("trajectory_figure",),
}  # fmt: skip
#: name -> the drawing module that defines it.
DRAWING_NAMES = {name: module for module, names in _DRAWING.items() for name in names}

if not TYPE_CHECKING:  # hidden from mypy, which would otherwise type every unknown name

    def __getattr__(name: str) -> object:
        """A name of the drawing modules (:data:`DRAWING_NAMES`), imported on first use."""
        module = DRAWING_NAMES.get(name)
        if module is None:
            raise AttributeError(f"module 'worker.plots' has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        globals()[name] = value
        return value


__all__ = [
    "BASELINE_EDGE_COLOR",
    "DPI",
    "FAILED_COLOR",
    "FIGSIZE",
    "HEIGHT_PX",
    "STABLE_COLOR",
    "UNSTABLE_COLOR",
    "WIDTH_PX",
    "PlotFormat",
    "ablation_figure",
    "analysis_figure",
    "analysis_plot",
    "fitness_figure",
    "fitness_plot",
    "new_figure",
    "render",
    "stability_map_figure",
    "step_sweep_figure",
    "step_sweeps_figure",
    "step_sweeps_plot",
    "study_boxes_figure",
    "study_curves_figure",
    "study_plot",
    "trajectory_figure",
]


def analysis_figure(result: AnalysisResult) -> Figure:
    """The figure of an analysis result: its kind's (:data:`worker.analyses.ANALYSES`)."""
    figure: Figure = ANALYSES[result.kind].figure(result)
    return figure


def analysis_plot(result: AnalysisResult, fmt: PlotFormat | str = PlotFormat.PNG) -> bytes:
    """:func:`analysis_figure` of ``result``, rendered."""
    from worker.plots.common import render

    return render(analysis_figure(result), fmt)


def fitness_plot(
    generations: Sequence[GenerationStats],
    *,
    criterion: Criterion | str,
    title: str | None = None,
    recovery_unit: RecoveryUnit | None = None,
    fmt: PlotFormat | str = PlotFormat.PNG,
) -> bytes:
    """:func:`fitness_figure` of ``generations``, rendered."""
    from worker.plots.common import render
    from worker.plots.curves import fitness_figure

    figure = fitness_figure(
        generations, criterion=criterion, title=title, recovery_unit=recovery_unit
    )
    return render(figure, fmt)


def step_sweeps_plot(
    labelled: Sequence[tuple[str, StepSweepResult]],
    title: str,
    fmt: PlotFormat | str = PlotFormat.PNG,
) -> bytes:
    """:func:`step_sweeps_figure` of ``labelled`` (label, sweep) pairs, rendered."""
    from worker.plots.common import render
    from worker.plots.curves import step_sweeps_figure

    return render(step_sweeps_figure(labelled, title), fmt)


def study_plot(
    name: str,
    groups: Sequence[GroupRuns],
    *,
    criterion: Criterion | str | None,
    recovery_unit: RecoveryUnit | None,
    title: str,
    fmt: PlotFormat | str = PlotFormat.PNG,
) -> bytes:
    """A study's figure ``name`` (``curves``: :func:`study_curves_figure`, ``boxes``:
    :func:`study_boxes_figure`) of ``groups``, rendered; ValueError for another name."""
    from worker.plots.common import render
    from worker.plots.studies import study_boxes_figure, study_curves_figure

    builders = {"curves": study_curves_figure, "boxes": study_boxes_figure}
    if name not in builders:
        raise ValueError(f"unknown study figure {name!r}; expected one of {sorted(builders)}")
    figure = builders[name](groups, criterion=criterion, recovery_unit=recovery_unit, title=title)
    return render(figure, fmt)
