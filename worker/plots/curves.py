"""Curves: figures against step height and against generation.

- **Step sweep** (:class:`~worker.analyses.step_sweep.StepSweepResult`, Fig. 15–16): left,
  success rate (%) against step height (m, negative = down) for the rule set and the
  non-adapting model; right, mean recovery (failed starts counted at the cap) against step
  height.
  :func:`step_sweeps_figure` draws several rule sets' sweeps (of the same heights and grid) on
  one figure, each labelled, with the non-adapting model once.
- **Fitness** (:func:`fitness_figure`, of :class:`~worker.results.GenerationStats`): per
  generation, top the success rate (%) of the best rule set, the mean and (dashed) the median;
  bottom the same for the mean recovery. The panel of the criterion being optimised is marked
  "optimised" and framed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from sim.params import RecoveryUnit
from worker.analyses.step_sweep import StepSweepResult
from worker.fitness import Criterion
from worker.plots.common import (
    BASELINE_COLOR,
    RULE_COLOR,
    floats,
    new_figure,
    recovery_label,
    suptitle,
)
from worker.results import GenerationStats

_CRITERIA = tuple(str(c) for c in Criterion)


def step_sweep_figure(result: StepSweepResult) -> Figure:
    """Success rate and mean recovery against step height, rule set vs non-adapting."""
    figure = _sweeps_figure([("rule set", result)], [RULE_COLOR], legend_size=8)
    suptitle(figure, "Step sweep", result)
    return figure


def step_sweeps_figure(labelled: Sequence[tuple[str, StepSweepResult]], title: str) -> Figure:
    """Success rate and mean recovery against step height of several rule sets (``labelled``:
    (label, sweep) pairs, the sweeps over the same heights) and the non-adapting model."""
    if not labelled:
        raise ValueError("no step sweep to draw")
    colors = colormaps["tab10"](np.arange(len(labelled)) % 10)
    figure = _sweeps_figure(labelled, list(colors), legend_size=7, markersize=4)
    figure.suptitle(title, fontsize=11)
    return figure


def _sweeps_figure(
    labelled: Sequence[tuple[str, StepSweepResult]],
    colors: Sequence[Any],
    *,
    legend_size: float,
    markersize: float | None = None,
) -> Figure:
    """The two panels of a step sweep: each labelled sweep in its color and the first one's
    non-adapting model, against the step height (m)."""
    figure = new_figure()
    rate_ax, recovery_ax = figure.subplots(1, 2)
    first = labelled[0][1]
    heights = floats(first.step_heights)
    order = np.argsort(heights)
    for ax, key, label in (
        (rate_ax, "success_rate", "success rate (%)"),
        (recovery_ax, "mean_recovery", "mean " + recovery_label(first.recovery_unit)),
    ):
        for (name, sweep), color in zip(labelled, colors, strict=True):
            values = floats(getattr(sweep, key))[order]
            ax.plot(heights[order], values, "o-", color=color, label=name, markersize=markersize)
        baseline = floats(getattr(first, f"baseline_{key}"))[order]
        ax.plot(heights[order], baseline, "s--", color=BASELINE_COLOR, label="non-adapting")
        ax.axvline(0.0, color="0.8", linewidth=0.8, zorder=0)
        ax.set_xlabel("step height (m, negative = down)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=legend_size)
    rate_ax.set_ylim(-2, 102)
    recovery_ax.set_ylim(bottom=0)
    rate_ax.set_title(f"step at t = {first.step_time:g} s", fontsize=9)
    recovery_ax.set_title("failed starts count at the cap", fontsize=9)
    return figure


def _series(generations: Sequence[GenerationStats], key: str) -> np.ndarray:
    return floats([getattr(g, key) for g in generations])


def _fitness_panel(
    ax: Axes,
    generations: Sequence[GenerationStats],
    metric: str,
    label: str,
    optimised: bool,
) -> None:
    x = _series(generations, "generation")
    styles = (("best", "-", "o", 1.8), ("mean", "-", "s", 1.2), ("median", "--", "^", 1.0))
    for stat, linestyle, marker, width in styles:
        ax.plot(x, _series(generations, f"{stat}_{metric}"), linestyle=linestyle, marker=marker,
                markersize=4, linewidth=width, label=stat)  # fmt: skip
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    if x.size and np.nanmin(x) == np.nanmax(x):  # one generation: an axis around it
        ax.set_xlim(np.nanmin(x) - 1, np.nanmax(x) + 1)
    if optimised:
        ax.set_title(f"{label} — optimised criterion", fontsize=9, fontweight="bold")
        for spine in ax.spines.values():
            spine.set_edgecolor(RULE_COLOR)
            spine.set_linewidth(2.0)
    else:
        ax.set_title(label, fontsize=9)


def fitness_figure(
    generations: Sequence[GenerationStats],
    *,
    criterion: Criterion | str,
    title: str | None = None,
    recovery_unit: RecoveryUnit | None = None,
) -> Figure:
    """Success rate and mean recovery per generation (recoveries in ``recovery_unit``, when
    known); ValueError for an unknown criterion."""
    criterion = str(criterion)
    if criterion not in _CRITERIA:
        raise ValueError(f"unknown criterion {criterion!r}; expected one of {list(_CRITERIA)}")
    figure = new_figure()
    figure.suptitle(title or f"Evolution — criterion {criterion.replace('_', ' ')}", fontsize=10)
    if not generations:
        figure.text(0.5, 0.5, "no generation yet", ha="center", va="center", fontsize=16)
        return figure
    rate_ax, recovery_ax = figure.subplots(2, 1, sharex=True)
    unit = recovery_unit or "s or episodes"
    _fitness_panel(rate_ax, generations, "success_rate", "success rate (%)",
                   criterion == Criterion.SUCCESS_RATE)  # fmt: skip
    _fitness_panel(recovery_ax, generations, "mean_recovery", f"mean recovery ({unit})",
                   criterion == Criterion.RECOVERY_TIME)  # fmt: skip
    rate_ax.set_ylim(-2, 102)
    recovery_ax.set_xlabel("generation")
    return figure
