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

Each analysis kind's figure is registered by its result model in
:data:`worker.plots.figures.ANALYSIS_FIGURES` (this package imports :mod:`worker.analyses`,
never the other way round).

Importing this package loads no Matplotlib (nor the results it draws): :class:`PlotFormat` is
declared in :mod:`worker.plots.formats` (which imports nothing), the ``*_plot`` functions
import the drawing modules when called, and the figure
builders and constants of the modules are imported on first use (PEP 562,
:func:`sim.lazy.lazy_names`). So the API process loads Matplotlib only for its first figure
request.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from sim.lazy import lazy_names
from worker.plots.formats import PlotFormat as PlotFormat

if TYPE_CHECKING:  # the names of the drawing modules (name as name), imported when first used
    from sim.params import RecoveryUnit
    from worker.analyses import AnalysisResultBase
    from worker.analyses.step_sweep import StepSweepResult
    from worker.fitness import Criterion
    from worker.plots.common import BASELINE_EDGE_COLOR as BASELINE_EDGE_COLOR
    from worker.plots.common import DPI as DPI
    from worker.plots.common import FAILED_COLOR as FAILED_COLOR
    from worker.plots.common import FIGSIZE as FIGSIZE
    from worker.plots.common import HEIGHT_PX as HEIGHT_PX
    from worker.plots.common import STABLE_COLOR as STABLE_COLOR
    from worker.plots.common import UNSTABLE_COLOR as UNSTABLE_COLOR
    from worker.plots.common import WIDTH_PX as WIDTH_PX
    from worker.plots.common import new_figure as new_figure
    from worker.plots.common import render as render
    from worker.plots.curves import fitness_figure as fitness_figure
    from worker.plots.curves import step_sweep_figure as step_sweep_figure
    from worker.plots.curves import step_sweeps_figure as step_sweeps_figure
    from worker.plots.figures import ANALYSIS_FIGURES as ANALYSIS_FIGURES
    from worker.plots.figures import analysis_figure as analysis_figure
    from worker.plots.maps import ablation_figure as ablation_figure
    from worker.plots.maps import stability_map_figure as stability_map_figure
    from worker.plots.studies import study_boxes_figure as study_boxes_figure
    from worker.plots.studies import study_curves_figure as study_curves_figure
    from worker.plots.trajectories import trajectory_figure as trajectory_figure
    from worker.replicates import GroupRuns
    from worker.results import GenerationStats
else:
    __getattr__, __dir__ = lazy_names(__name__)


def analysis_plot(result: AnalysisResultBase, fmt: PlotFormat | str = PlotFormat.PNG) -> bytes:
    """:func:`analysis_figure` of ``result``, rendered."""
    from worker.plots.common import render
    from worker.plots.figures import analysis_figure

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
