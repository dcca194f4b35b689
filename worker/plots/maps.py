"""Stability maps: one cell per start (x: start angle, y: start stiffness).

- **Stability map** (:class:`~worker.analyses.stability_map.StabilityMapResult`, paper Fig. 2
  and 10): succeeded starts are shaded by recovery, darker = quicker, on a colour bar from 0 to the
  recovery cap; failed starts are grey. The non-adapting model's stable region on the same grid
  and scenario (the 'J' curve) is outlined in red.
- **Ablation** (:class:`~worker.analyses.ablation.AblationResult`, Fig. 12): one small stability
  map per variant (both parameters adapt, only α, only k, none), on one shared colour scale.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection, QuadMesh
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from worker.analyses.ablation import AblationResult
from worker.analyses.stability_map import StabilityMapResult
from worker.plots.common import (
    BASELINE_EDGE_COLOR,
    FAILED_COLOR,
    RECOVERY_CMAP,
    bools,
    floats,
    grid_edges,
    label_map_axes,
    new_figure,
    recovery_label,
    recovery_norm,
    recovery_text,
    suptitle,
)

_VARIANT_LABELS = {
    "both": "α and k adapt",
    "angle": "only α adapts",
    "stiffness": "only k adapts",
    "none": "no adaptation",
}


def draw_map(
    ax: Axes,
    edges: tuple[np.ndarray, np.ndarray],
    success: np.ndarray,
    recovery: np.ndarray,
    norm: Normalize,
) -> QuadMesh:
    """Cells (A × K arrays) shaded by recovery where they succeeded, grey where they failed."""
    shaded = np.ma.masked_array(recovery, mask=~success)
    return ax.pcolormesh(edges[0], edges[1], shaded.T, cmap=RECOVERY_CMAP, norm=norm)


def outline(ax: Axes, edges: tuple[np.ndarray, np.ndarray], mask: np.ndarray) -> None:
    """Outline the union of the True cells of an A × K mask (the non-adapting stable region)."""
    x, y = edges
    padded = np.pad(mask, 1, constant_values=False)
    across = padded[1:, 1:-1] != padded[:-1, 1:-1]  # (A + 1, K): a side at x[i]
    along = padded[1:-1, 1:] != padded[1:-1, :-1]  # (A, K + 1): a side at y[j]
    segments = [[(x[i], y[j]), (x[i], y[j + 1])] for i, j in np.argwhere(across)]
    segments += [[(x[i], y[j]), (x[i + 1], y[j])] for i, j in np.argwhere(along)]
    if segments:
        ax.add_collection(LineCollection(segments, colors=BASELINE_EDGE_COLOR, linewidths=1.8))


def _map_legend(figure: Figure, *, failed: bool, baseline_rate: float) -> None:
    """Below the axes, so that no cell is hidden."""
    handles: list[Any] = []
    if failed:
        handles.append(Patch(facecolor=FAILED_COLOR, label="failed start"))
    label = f"non-adapting stable region ({baseline_rate:.1f}% of starts)"
    handles.append(Line2D([], [], color=BASELINE_EDGE_COLOR, linewidth=1.8, label=label))
    figure.legend(handles=handles, loc="outside lower center", ncols=2, fontsize=8)


def stability_map_figure(result: StabilityMapResult) -> Figure:
    """Recovery per start, failures grey, the non-adapting stable region outlined."""
    figure = new_figure()
    ax = figure.subplots()
    edges = grid_edges(result)
    success, recovery = bools(result.success), floats(result.recovery)
    unit = result.recovery_unit
    mesh = draw_map(ax, edges, success, recovery, recovery_norm(result))
    outline(ax, edges, bools(result.baseline_success))
    figure.colorbar(mesh, ax=ax, label=recovery_label(unit) + " of succeeded starts")
    label_map_axes(ax)
    ax.set_title(
        f"success {result.success_rate:.1f}% of {success.size} starts · "
        f"mean recovery {recovery_text(result.mean_recovery, unit)}\n(non-adapting: "
        f"{result.baseline_success_rate:.1f}%, "
        f"{recovery_text(result.baseline_mean_recovery, unit)})",
        fontsize=9,
    )
    _map_legend(figure, failed=bool((~success).any()), baseline_rate=result.baseline_success_rate)
    suptitle(figure, "Stability map", result)
    return figure


def ablation_figure(result: AblationResult) -> Figure:
    """One stability map per variant on a shared colour scale."""
    figure = new_figure()
    variants = result.variants
    if not variants:
        figure.text(0.5, 0.5, "no variants", ha="center", va="center", fontsize=14)
        suptitle(figure, "Ablation", result)
        return figure
    ncols = math.ceil(math.sqrt(len(variants)))
    nrows = math.ceil(len(variants) / ncols)
    axes = figure.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
    edges, unit = grid_edges(result), result.recovery_unit
    norm = recovery_norm(result)
    for index, (ax, variant) in enumerate(zip(axes.flat, variants, strict=False)):
        draw_map(ax, edges, bools(variant.success), floats(variant.recovery), norm)
        label_map_axes(ax, left=index % ncols == 0, bottom=index // ncols == nrows - 1)
        adapt = str(variant.adapt)
        ax.set_title(
            f"{_VARIANT_LABELS.get(adapt, adapt)}: {variant.success_rate:.1f}%, "
            f"{recovery_text(variant.mean_recovery, unit)}",
            fontsize=9,
        )
    for ax in list(axes.flat)[len(variants) :]:
        ax.set_visible(False)
    shared = ScalarMappable(norm=norm, cmap=RECOVERY_CMAP)
    figure.colorbar(shared, ax=list(axes.flat), label=recovery_label(unit) + " (grey: failed)")
    suptitle(figure, "Ablation", result)
    return figure
