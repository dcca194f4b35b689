"""A study's figures, of its groups (:class:`worker.replicates.GroupRuns`), each group in its own
colour (tab10, by group index):

- **Curves** (:func:`study_curves_figure`): every run's best so far against generation, thin,
  and each group's median over its runs, bold; top the success rate (%), bottom the mean
  recovery (in the runs' unit). The panel of the criterion optimised is marked "optimised".
- **Boxes** (:func:`study_boxes_figure`): one box per group of its runs' final figures (the
  median line, the quartile box, whiskers to 1.5 IQR), its runs drawn over it as points; left
  the success rate (%), right the mean recovery.
"""

from __future__ import annotations

import textwrap
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from sim.params import RecoveryUnit
from worker.fitness import Criterion
from worker.plots.common import RULE_COLOR, new_figure
from worker.replicates import GroupRuns, RunCurve

#: The two figures drawn, as :class:`~worker.replicates.GroupRuns` names them.
FIGURES = ("success_rate", "mean_recovery")
#: The width of a group's median curve and of a single run's curve (points).
MEDIAN_WIDTH, RUN_WIDTH = 2.8, 0.9
#: Up to this many groups are named (a legend, tick labels); beyond, by their index.
MAX_NAMED = 12


def group_colors(count: int) -> list[Any]:
    """One colour per group, tab10 cycled."""
    return list(colormaps["tab10"](np.arange(count) % 10))


def axis_labels(recovery_unit: RecoveryUnit | None) -> dict[str, str]:
    """The y label of each figure (a recovery in its unit; 's or episodes' when unknown)."""
    unit = recovery_unit or "s or episodes"
    return {"success_rate": "success rate (%)", "mean_recovery": f"mean recovery ({unit})"}


def median_curve(curves: Sequence[RunCurve], name: str) -> tuple[np.ndarray, np.ndarray]:
    """Per generation any run recorded, the median of ``name`` over the runs that recorded it:
    (generations, medians)."""
    last = max(int(curve.generation.max()) for curve in curves if curve.generation.size)
    table = np.full((len(curves), last + 1), np.nan)
    for row, curve in zip(table, curves, strict=True):
        row[curve.generation] = getattr(curve, name)
    present = ~np.isnan(table).all(axis=0)
    with warnings.catch_warnings():  # columns some runs lack
        warnings.simplefilter("ignore", RuntimeWarning)
        medians = np.nanmedian(table[:, present], axis=0)
    return np.flatnonzero(present), medians


def optimised(name: str, criterion: Criterion | str | None) -> bool:
    """Whether figure ``name`` is the one ``criterion`` optimises (never for None)."""
    if criterion is None:
        return False
    return (name == "success_rate") == (Criterion(criterion) is Criterion.SUCCESS_RATE)


def _mark_optimised(ax: Axes, label: str, optimised: bool) -> None:
    if optimised:
        ax.set_title(f"{label} — optimised criterion", fontsize=9, fontweight="bold")
        for spine in ax.spines.values():
            spine.set_edgecolor(RULE_COLOR)
            spine.set_linewidth(2.0)
    else:
        ax.set_title(label, fontsize=9)


def _empty(figure: Figure, groups: Sequence[GroupRuns]) -> bool:
    """Write 'no finished run yet' on the figure when no group has a run."""
    if any(len(group.success_rate) for group in groups):
        return False
    figure.text(0.5, 0.5, "no finished run yet", ha="center", va="center", fontsize=16)
    return True


def study_curves_figure(
    groups: Sequence[GroupRuns],
    *,
    criterion: Criterion | str | None,
    recovery_unit: RecoveryUnit | None,
    title: str,
) -> Figure:
    """Every run's best so far per generation, thin, and each group's median, bold, in the
    group's colour; ``criterion`` (None when the groups differ) marks its panel."""
    figure = new_figure()
    figure.suptitle(title, fontsize=10)
    if _empty(figure, groups):
        return figure
    axes = figure.subplots(2, 1, sharex=True)
    labels = axis_labels(recovery_unit)
    colors = group_colors(len(groups))
    for ax, name in zip(axes, FIGURES, strict=True):
        for group, color in zip(groups, colors, strict=True):
            curves = [curve for curve in group.curves if curve.generation.size]
            for curve in curves:
                ax.plot(curve.generation, getattr(curve, name), color=color,
                        linewidth=RUN_WIDTH, alpha=0.45, gid="run")  # fmt: skip
            if curves:
                x, median = median_curve(curves, name)
                ax.plot(x, median, color=color, linewidth=MEDIAN_WIDTH, marker="o",
                        markersize=4, gid="median",
                        label=f"{group.label} (median of {len(curves)})")  # fmt: skip
        ax.set_ylabel(labels[name])
        ax.grid(alpha=0.3)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        _mark_optimised(ax, labels[name], optimised(name, criterion))
    axes[0].set_ylim(-2, 102)
    if len(groups) <= MAX_NAMED:
        axes[0].legend(fontsize=7, loc="best")
    else:
        figure.suptitle(f"{title} — {len(groups)} groups, coloured by index", fontsize=10)
    axes[1].set_xlabel("generation")
    return figure


def study_boxes_figure(
    groups: Sequence[GroupRuns],
    *,
    criterion: Criterion | str | None,
    recovery_unit: RecoveryUnit | None,
    title: str,
) -> Figure:
    """One box per group of its runs' final figures, the runs as points over it (spread
    sideways evenly, not at random, so the figure is reproducible)."""
    figure = new_figure()
    figure.suptitle(title, fontsize=10)
    if _empty(figure, groups):
        return figure
    axes = figure.subplots(1, 2)
    labels = axis_labels(recovery_unit)
    colors = group_colors(len(groups))
    positions = np.arange(len(groups))
    if len(groups) <= MAX_NAMED:
        ticks = [textwrap.fill(group.label, 22) for group in groups]
    else:
        ticks = [str(i) if i % max(1, len(groups) // MAX_NAMED) == 0 else "" for i in positions]
    for ax, name in zip(axes, FIGURES, strict=True):
        filled = [(p, group) for p, group in zip(positions, groups, strict=True)
                  if len(getattr(group, name))]  # fmt: skip
        boxes = ax.boxplot(
            [getattr(group, name) for _, group in filled],
            positions=[p for p, _ in filled],
            widths=0.5,
            patch_artist=True,
            showfliers=False,
            medianprops={"color": "black", "gid": "median"},
        )
        for patch, (p, _) in zip(boxes["boxes"], filled, strict=True):
            patch.set_facecolor((*colors[p][:3], 0.3))
            patch.set_edgecolor(colors[p])
        for p, group in filled:
            values = np.asarray(getattr(group, name), dtype=float)
            spread = np.linspace(-0.12, 0.12, len(values)) if len(values) > 1 else np.zeros(1)
            ax.scatter(p + spread, values, color=colors[p], edgecolor="black", linewidth=0.5,
                       zorder=3, s=28, gid="runs")  # fmt: skip
        ax.set_xticks(positions, ticks, fontsize=7, rotation=30 if len(groups) > 4 else 0)
        ax.set_xlim(-0.6, len(groups) - 0.4)
        ax.set_ylabel(labels[name])
        ax.grid(alpha=0.3, axis="y")
        _mark_optimised(ax, labels[name], optimised(name, criterion))
    axes[0].set_ylim(-2, 102)
    return figure
