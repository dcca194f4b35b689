"""What every figure shares: size, colours, the recovery scale and small helpers.

Every figure is 9 × 6 in at 100 dpi: a PNG is exactly 900 × 600 px. The figures are built on
:class:`matplotlib.figure.Figure` with the Agg canvas, never pyplot, so that they can be rendered
in threads.
"""

from __future__ import annotations

import textwrap
from io import BytesIO
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import Colormap, ListedColormap, Normalize
from matplotlib.figure import Figure

import sim
from worker.analyses.spec import AnalysisResultBase
from worker.plots.formats import PlotFormat

WIDTH_PX, HEIGHT_PX = 900, 600
DPI = 100
FIGSIZE = (WIDTH_PX / DPI, HEIGHT_PX / DPI)  # inches

FAILED_COLOR = "#9a9a9a"  # grey: starts that did not find a stable gait
BASELINE_EDGE_COLOR = "#d62728"  # red outline of the non-adapting stable region
STABLE_COLOR = "#f5d142"  # yellow: stable starts of the non-adapting model (paper Fig. 2)
UNSTABLE_COLOR = "#e4e4e4"  # light grey behind trajectories
RULE_COLOR, BASELINE_COLOR = "tab:blue", "0.35"

#: Recovery shading, darker = quicker (0 → dark blue, the cap → light blue), grey for failures.
RECOVERY_CMAP: Colormap = ListedColormap(
    colormaps["Blues"](np.linspace(0.95, 0.25, 256)), name="slipevo_recovery"
).with_extremes(bad=FAILED_COLOR)


def new_figure() -> Figure:
    """An empty 900 × 600 px figure with constrained layout and an Agg canvas."""
    figure = Figure(figsize=FIGSIZE, dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def render(figure: Figure, fmt: PlotFormat | str = PlotFormat.PNG) -> bytes:
    """The figure as PNG (exactly WIDTH_PX × HEIGHT_PX) or SVG bytes; ValueError for others."""
    kind = PlotFormat(str(fmt).lower())
    figure.set_size_inches(*FIGSIZE)
    buffer = BytesIO()
    metadata = {"Date": None} if kind is PlotFormat.SVG else None
    figure.savefig(buffer, format=kind.value, dpi=DPI, metadata=metadata)
    return buffer.getvalue()


def floats(values: Any) -> np.ndarray:
    """``values`` (a list, nested lists or an array) as a float array."""
    return np.asarray(values, dtype=float)


def bools(values: Any) -> np.ndarray:
    return np.asarray(values, dtype=bool)


def edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around equally or unequally spaced cell centres, shape (n + 1,)."""
    if centres.size == 1:
        half = 0.05 * abs(float(centres[0])) or 0.5
        return np.array([centres[0] - half, centres[0] + half])
    middle = (centres[1:] + centres[:-1]) / 2
    return np.concatenate(
        [
            [centres[0] - (middle[0] - centres[0])],
            middle,
            [centres[-1] + (centres[-1] - middle[-1])],
        ]
    )


def grid_edges(result: AnalysisResultBase) -> tuple[np.ndarray, np.ndarray]:
    """Cell edges of the result's grid: angles (deg) and stiffness (kN/m)."""
    grid = result.grid
    return edges(floats(grid.angles)), edges(floats(grid.stiffness) / 1000.0)


def is_offline(result: AnalysisResultBase) -> bool:
    return result.mode == sim.Mode.OFFLINE


def recovery_text(value: float, unit: str) -> str:
    """'4.20 s' or '3.1 episodes'."""
    number = float(value)
    return f"{number:.1f} episodes" if unit.startswith("episode") else f"{number:.2f} s"


def recovery_label(unit: str) -> str:
    return "recovery (episodes)" if unit.startswith("episode") else "recovery time (s)"


def rule_text(result: AnalysisResultBase, width: int = 110) -> str:
    """The readable rule set, wrapped ('non-adapting …' when there is none)."""
    return "\n".join(textwrap.wrap(result.rendering or "non-adapting model", width))


def suptitle(figure: Figure, heading: str, result: AnalysisResultBase) -> None:
    figure.suptitle(f"{heading} — {result.mode} learning\n{rule_text(result)}", fontsize=10)


def label_map_axes(ax: Axes, *, left: bool = True, bottom: bool = True) -> None:
    if bottom:
        ax.set_xlabel("attack angle α (deg)")
    if left:
        ax.set_ylabel("stiffness k (kN/m)")


def recovery_norm(result: AnalysisResultBase) -> Normalize:
    """0 to the recovery cap."""
    top = float(result.recovery_cap)
    return Normalize(vmin=0.0, vmax=top if top > 0 else 1.0)
