"""Figures of rule-set analyses and evolution runs, rendered to PNG or SVG bytes.

Every figure is 9 × 6 in at 100 dpi: a PNG is exactly 900 × 600 px. The figures are built on
:class:`matplotlib.figure.Figure` with the Agg canvas, never pyplot, so that they can be rendered
in threads. Axes everywhere: attack angle α in degrees, leg stiffness k in kN/m, step height and
body position in metres, recovery in seconds (online) or episodes (offline; the result's
``recovery_unit``).

- **Stability map** (``kind="stability_map"``, paper Fig. 2 and 10): one cell per start
  (x: start angle, y: start stiffness). Succeeded starts are shaded by recovery time, darker =
  quicker, on a colour bar from 0 to the recovery cap; failed starts are grey. The non-adapting
  model's stable region on the same grid and scenario (the 'J' curve) is outlined in red.
- **Step sweep** (``kind="step_sweep"``, Fig. 15–16): left, success rate (%) against step
  height (m, negative = down) for the rule set and the non-adapting model; right, mean
  recovery (failed starts counted at the cap) against step height.
- **Ablation** (``kind="ablation"``, Fig. 12): one small stability map per variant (both
  parameters adapt, only α, only k, none), on one shared colour scale.
- **Trajectory** (``kind="trajectory"``, Fig. 9, 13, 14, 17): left, each run's path through
  (α, k) — the start, then the parameters after every apex update — over the non-adapting
  stability map (stable starts yellow, unstable light grey); circle = start, star = end, one
  colour per run. Right, the body path y against x (m) with the ground; offline, the episodes
  one after the other along x (each starts where the previous one fell), coloured by episode
  on a colour bar when there is one run, else by run with each fall marked ×.
- **Fitness** (:func:`fitness_figure`): per generation, top the success rate (%) of the best
  rule set, the mean and (dashed) the median; bottom the same for the mean recovery. The panel
  of the criterion being optimised is marked "optimised" and framed.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable, Mapping, Sequence
from enum import StrEnum
from io import BytesIO
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection, QuadMesh
from matplotlib.colors import Colormap, ListedColormap, Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator


class PlotFormat(StrEnum):
    """Output formats of :func:`render`."""

    PNG = "png"
    SVG = "svg"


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

_VARIANT_LABELS = {
    "both": "α and k adapt",
    "angle": "only α adapts",
    "stiffness": "only k adapts",
    "none": "no adaptation",
}
_CRITERIA = ("success_rate", "recovery_time")


# --- rendering ------------------------------------------------------------------------------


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


def analysis_plot(result: Mapping[str, Any], fmt: PlotFormat | str = PlotFormat.PNG) -> bytes:
    """:func:`analysis_figure` of ``result``, rendered."""
    return render(analysis_figure(result), fmt)


def fitness_plot(
    generations: Sequence[Mapping[str, Any]],
    *,
    criterion: str,
    title: str | None = None,
    fmt: PlotFormat | str = PlotFormat.PNG,
) -> bytes:
    """:func:`fitness_figure` of ``generations``, rendered."""
    return render(fitness_figure(generations, criterion=criterion, title=title), fmt)


def analysis_figure(result: Mapping[str, Any]) -> Figure:
    """The figure of an analysis result, by its ``kind``; ValueError for an unknown kind."""
    kind = result.get("kind")
    builder = _BUILDERS.get(str(kind))
    if builder is None:
        raise ValueError(f"unknown analysis kind {kind!r}; expected one of {sorted(_BUILDERS)}")
    return builder(result)


# --- small helpers --------------------------------------------------------------------------


def _floats(values: Any) -> np.ndarray:
    """``values`` (list or array; None → NaN) as a float array."""
    array = np.asarray(values, dtype=object)
    return np.where(array == None, np.nan, array).astype(float)  # noqa: E711


def _bools(values: Any) -> np.ndarray:
    return np.asarray(values, dtype=bool)


def _edges(centres: np.ndarray) -> np.ndarray:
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


def _grid_edges(result: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Cell edges of the result's grid: angles (deg) and stiffness (kN/m)."""
    grid = result["grid"]
    return _edges(_floats(grid["angles"])), _edges(_floats(grid["stiffness"]) / 1000.0)


def _unit(result: Mapping[str, Any]) -> str:
    return str(result.get("recovery_unit") or ("episodes" if _is_offline(result) else "seconds"))


def _is_offline(result: Mapping[str, Any]) -> bool:
    return str(result.get("mode", "online")) == "offline"


def _recovery_text(value: Any, unit: str) -> str:
    """'4.20 s' or '3.1 episodes'."""
    number = float(value) if value is not None else math.nan
    return f"{number:.1f} episodes" if unit.startswith("episode") else f"{number:.2f} s"


def _recovery_label(unit: str) -> str:
    return "recovery (episodes)" if unit.startswith("episode") else "recovery time (s)"


def _rule_text(result: Mapping[str, Any], width: int = 110) -> str:
    """The readable rule set, wrapped; 'non-adapting model' when there is none."""
    rendering = str(result.get("rendering") or "non-adapting model")
    return "\n".join(textwrap.wrap(rendering, width))


def _suptitle(figure: Figure, heading: str, result: Mapping[str, Any]) -> None:
    mode = str(result.get("mode", "online"))
    figure.suptitle(f"{heading} — {mode} learning\n{_rule_text(result)}", fontsize=10)


def _label_map_axes(ax: Axes, *, left: bool = True, bottom: bool = True) -> None:
    if bottom:
        ax.set_xlabel("attack angle α (deg)")
    if left:
        ax.set_ylabel("stiffness k (kN/m)")


def _recovery_norm(result: Mapping[str, Any], recovery: np.ndarray) -> Normalize:
    """0 to the recovery cap (or the largest recovery when there is no cap)."""
    cap = result.get("recovery_cap")
    top = float(cap) if cap is not None else float(np.nanmax(recovery, initial=0.0))
    return Normalize(vmin=0.0, vmax=top if top > 0 else 1.0)


# --- stability maps -------------------------------------------------------------------------


def _draw_map(
    ax: Axes,
    edges: tuple[np.ndarray, np.ndarray],
    success: np.ndarray,
    recovery: np.ndarray,
    norm: Normalize,
) -> QuadMesh:
    """Cells (A × K arrays) shaded by recovery where they succeeded, grey where they failed."""
    shaded = np.ma.masked_array(recovery, mask=~success)
    return ax.pcolormesh(edges[0], edges[1], shaded.T, cmap=RECOVERY_CMAP, norm=norm)


def _outline(ax: Axes, edges: tuple[np.ndarray, np.ndarray], mask: np.ndarray) -> None:
    """Outline the union of the True cells of an A × K mask (the non-adapting stable region)."""
    x, y = edges
    padded = np.pad(mask, 1, constant_values=False)
    across = padded[1:, 1:-1] != padded[:-1, 1:-1]  # (A + 1, K): a side at x[i]
    along = padded[1:-1, 1:] != padded[1:-1, :-1]  # (A, K + 1): a side at y[j]
    segments = [[(x[i], y[j]), (x[i], y[j + 1])] for i, j in np.argwhere(across)]
    segments += [[(x[i], y[j]), (x[i + 1], y[j])] for i, j in np.argwhere(along)]
    if segments:
        ax.add_collection(LineCollection(segments, colors=BASELINE_EDGE_COLOR, linewidths=1.8))


def _map_legend(figure: Figure, *, failed: bool, baseline_rate: Any) -> None:
    """Below the axes, so that no cell is hidden."""
    handles: list[Any] = []
    if failed:
        handles.append(Patch(facecolor=FAILED_COLOR, label="failed start"))
    if baseline_rate is not None:
        label = f"non-adapting stable region ({float(baseline_rate):.1f}% of starts)"
        handles.append(Line2D([], [], color=BASELINE_EDGE_COLOR, linewidth=1.8, label=label))
    if handles:
        figure.legend(handles=handles, loc="outside lower center", ncols=2, fontsize=8)


def stability_map_figure(result: Mapping[str, Any]) -> Figure:
    """Recovery per start, failures grey, the non-adapting stable region outlined."""
    figure = new_figure()
    ax = figure.subplots()
    edges = _grid_edges(result)
    success, recovery = _bools(result["success"]), _floats(result["recovery"])
    unit = _unit(result)
    mesh = _draw_map(ax, edges, success, recovery, _recovery_norm(result, recovery))
    baseline = result.get("baseline_success")
    if baseline is not None:
        _outline(ax, edges, _bools(baseline))
    figure.colorbar(mesh, ax=ax, label=_recovery_label(unit) + " of succeeded starts")
    _label_map_axes(ax)
    ax.set_title(
        f"success {float(result['success_rate']):.1f}% of {success.size} starts · "
        f"mean recovery {_recovery_text(result['mean_recovery'], unit)}"
        + _baseline_suffix(result, unit),
        fontsize=9,
    )
    _map_legend(figure, failed=bool((~success).any()), baseline_rate=_baseline_rate(result))
    _suptitle(figure, "Stability map", result)
    return figure


def _baseline_rate(result: Mapping[str, Any]) -> Any:
    if result.get("baseline_success") is None:
        return None
    rate = result.get("baseline_success_rate")
    return rate if rate is not None else 100.0 * float(_bools(result["baseline_success"]).mean())


def _baseline_suffix(result: Mapping[str, Any], unit: str) -> str:
    rate, mean = result.get("baseline_success_rate"), result.get("baseline_mean_recovery")
    if rate is None or mean is None:
        return ""
    return f"\n(non-adapting: {float(rate):.1f}%, {_recovery_text(mean, unit)})"


def ablation_figure(result: Mapping[str, Any]) -> Figure:
    """One stability map per variant on a shared colour scale."""
    figure = new_figure()
    variants = list(result.get("variants") or [])
    if not variants:
        figure.text(0.5, 0.5, "no variants", ha="center", va="center", fontsize=14)
        _suptitle(figure, "Ablation", result)
        return figure
    ncols = math.ceil(math.sqrt(len(variants)))
    nrows = math.ceil(len(variants) / ncols)
    axes = figure.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True)
    edges, unit = _grid_edges(result), _unit(result)
    recoveries = [_floats(v["recovery"]) for v in variants]
    norm = _recovery_norm(result, np.concatenate([r.ravel() for r in recoveries]))
    baseline = result.get("baseline_success")
    for index, (ax, variant) in enumerate(zip(axes.flat, variants, strict=False)):
        _draw_map(ax, edges, _bools(variant["success"]), recoveries[index], norm)
        if baseline is not None:
            _outline(ax, edges, _bools(baseline))
        _label_map_axes(ax, left=index % ncols == 0, bottom=index // ncols == nrows - 1)
        adapt = str(variant.get("adapt", "?"))
        ax.set_title(
            f"{_VARIANT_LABELS.get(adapt, adapt)}: {float(variant['success_rate']):.1f}%, "
            f"{_recovery_text(variant['mean_recovery'], unit)}",
            fontsize=9,
        )
    for ax in list(axes.flat)[len(variants) :]:
        ax.set_visible(False)
    shared = ScalarMappable(norm=norm, cmap=RECOVERY_CMAP)
    figure.colorbar(shared, ax=list(axes.flat), label=_recovery_label(unit) + " (grey: failed)")
    _suptitle(figure, "Ablation", result)
    return figure


# --- step sweep -----------------------------------------------------------------------------


def step_sweep_figure(result: Mapping[str, Any]) -> Figure:
    """Success rate and mean recovery against step height, rule set vs non-adapting."""
    figure = new_figure()
    rate_ax, recovery_ax = figure.subplots(1, 2)
    heights = _floats(result["step_heights"])
    order = np.argsort(heights)
    unit = _unit(result)
    panels = (
        (rate_ax, "success_rate", "success rate (%)"),
        (recovery_ax, "mean_recovery", "mean " + _recovery_label(unit)),
    )
    for ax, key, label in panels:
        ours = _floats(result[key])[order]
        ax.plot(heights[order], ours, "o-", color=RULE_COLOR, label="rule set")
        if result.get("baseline_" + key) is not None:
            theirs = _floats(result["baseline_" + key])[order]
            ax.plot(heights[order], theirs, "s--", color=BASELINE_COLOR, label="non-adapting")
        ax.axvline(0.0, color="0.8", linewidth=0.8, zorder=0)
        ax.set_xlabel("step height (m, negative = down)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    rate_ax.set_ylim(-2, 102)
    recovery_ax.set_ylim(bottom=0)
    rate_ax.set_title(f"step at t = {float(result.get('step_time', 0.0)):g} s", fontsize=9)
    recovery_ax.set_title("failed starts count at the cap", fontsize=9)
    _suptitle(figure, "Step sweep", result)
    return figure


# --- trajectories ---------------------------------------------------------------------------


def _run_colors(n: int) -> list[Any]:
    """Distinct colours for n runs: tab10 without its grey and olive, then a sampled rainbow."""
    tab = colormaps["tab10"]
    base = [tab(i) for i in (0, 1, 2, 3, 4, 5, 6, 9)]
    if n <= len(base):
        return base[:n]
    return [colormaps["turbo"](x) for x in np.linspace(0.05, 0.95, n)]


def _parameter_path(run: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """α (deg) and k (kN/m): the start, every apex update, and the final parameters."""
    start = _floats(run["start"])
    alpha = np.concatenate([[start[0]], _floats(run.get("alpha", []))])
    k = np.concatenate([[start[1]], _floats(run.get("k", []))])
    final_alpha, final_k = run.get("final_alpha"), run.get("final_k")
    if final_alpha is not None and final_k is not None:
        end = (float(final_alpha), float(final_k))
        if (alpha[-1], k[-1]) != end:
            alpha, k = np.append(alpha, end[0]), np.append(k, end[1])
    return alpha, k / 1000.0


def _run_label(run: Mapping[str, Any], offline: bool) -> str:
    """'(65.0°, 10.0 kN/m): stable after 4.99 s' (online) or '… after 2 failed episodes'."""
    start = _floats(run["start"])
    recovery = float(run.get("recovery") or 0.0)
    if not run.get("success"):
        outcome = "failed"
    elif offline:
        outcome = f"stable after {recovery:g} failed episodes"
    else:
        outcome = f"stable after {recovery:.2f} s"
    return f"({start[0]:.1f}°, {start[1] / 1000:.1f} kN/m): {outcome}"


def _draw_parameter_paths(
    ax: Axes, result: Mapping[str, Any], runs: list[Mapping[str, Any]], colors: list[Any]
) -> None:
    edges = _grid_edges(result)
    baseline = result.get("baseline_success")
    if baseline is not None:
        cells = _bools(baseline).astype(float).T
        shading = ListedColormap([UNSTABLE_COLOR, STABLE_COLOR])
        ax.pcolormesh(edges[0], edges[1], cells, cmap=shading, vmin=0, vmax=1, zorder=0)
    label_runs = len(runs) <= 8
    for run, color in zip(runs, colors, strict=True):
        alpha, k = _parameter_path(run)
        label = _run_label(run, _is_offline(result)) if label_runs else None
        ax.plot(alpha, k, "-", color=color, linewidth=1.3, marker=".", markersize=4, label=label)
        ax.plot(alpha[0], k[0], "o", color=color, markersize=8, markeredgecolor="black")
        ax.plot(alpha[-1], k[-1], "*", color=color, markersize=13, markeredgecolor="black")
    handles, _ = ax.get_legend_handles_labels()
    handles += [
        Line2D([], [], marker="o", linestyle="", color="0.5", markeredgecolor="k", label="start"),
        Line2D([], [], marker="*", linestyle="", color="0.5", markeredgecolor="k", label="end"),
    ]
    if baseline is not None:
        handles.append(Patch(facecolor=STABLE_COLOR, label="non-adapting stable start"))
    figure = ax.get_figure()
    if isinstance(figure, Figure):  # below the axes: the legend hides no part of a path
        figure.legend(handles=handles, loc="outside lower center", ncols=3, fontsize=7)
    _label_map_axes(ax)
    ax.set_title("α–k after every apex update, over the non-adapting map", fontsize=9)


def _episode_segments(
    run: Mapping[str, Any],
) -> list[tuple[int, np.ndarray, np.ndarray, np.ndarray]]:
    """(episode, t, x, y) of each episode, x offset so that each starts where the last ended."""
    t, x, y = (_floats(run.get(key, [])) for key in ("path_t", "path_x", "path_y"))
    episode = np.asarray(run.get("path_episode", np.ones(t.size)), dtype=int)
    segments, offset = [], 0.0
    for number in np.unique(episode):
        pick = episode == number
        xs = x[pick] + offset
        segments.append((int(number), t[pick], xs, y[pick]))
        offset = float(xs[-1]) if xs.size else offset
    return segments


def _draw_ground(ax: Axes, t: np.ndarray, x: np.ndarray, scenario: Mapping[str, Any]) -> None:
    """The ground under the path: at 0, then at step_height from step_time (s) on."""
    height = float(scenario.get("step_height") or 0.0)
    step_time = scenario.get("step_time")
    step_time = math.inf if step_time is None else float(step_time)
    ground = np.where(t >= step_time, height, 0.0)
    ax.plot(x, ground, color="0.45", linewidth=0.8, zorder=0, gid="ground")


def _draw_body_paths(
    ax: Axes, result: Mapping[str, Any], runs: list[Mapping[str, Any]], colors: list[Any]
) -> None:
    offline = _is_offline(result)
    scenario = result.get("scenario") or {}
    figure = ax.get_figure()
    for run, color in zip(runs, colors, strict=True):
        segments = _episode_segments(run)
        by_episode = offline and len(runs) == 1 and len(segments) > 1
        norm = Normalize(1, max(2, segments[-1][0])) if segments else Normalize(1, 2)
        for number, t, x, y in segments:
            line_color = colormaps["viridis"](norm(number)) if by_episode else color
            ax.plot(x, y, color=line_color, linewidth=1.0)
            _draw_ground(ax, t, x, scenario)
            if offline and len(segments) > 1 and x.size:
                ax.plot(x[-1], y[-1], "x", color=line_color, markersize=5)
        if by_episode and isinstance(figure, Figure):
            mappable = ScalarMappable(norm=norm, cmap=colormaps["viridis"])
            bar = figure.colorbar(mappable, ax=ax, label="episode", pad=0.01)
            bar.locator = MaxNLocator(integer=True)
            bar.update_ticks()
    ax.set_xlabel("x (m, episodes one after the other)" if offline else "x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("body path" + (" per episode" if offline else ""), fontsize=9)
    ax.grid(alpha=0.3)


def trajectory_figure(result: Mapping[str, Any]) -> Figure:
    """α–k paths over the non-adapting map (left) and the body paths (right)."""
    figure = new_figure()
    runs = list(result.get("runs") or [])
    left, right = figure.subplots(1, 2, width_ratios=[3, 2])
    colors = _run_colors(len(runs))
    _draw_parameter_paths(left, result, runs, colors)
    _draw_body_paths(right, result, runs, colors)
    if not runs:
        right.text(0.5, 0.5, "no runs", ha="center", va="center", transform=right.transAxes)
    _suptitle(figure, "Trajectories", result)
    return figure


# --- fitness over generations ---------------------------------------------------------------


def _series(generations: Sequence[Mapping[str, Any]], key: str) -> np.ndarray:
    return _floats([g.get(key) for g in generations])


def _fitness_panel(
    ax: Axes,
    generations: Sequence[Mapping[str, Any]],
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
    generations: Sequence[Mapping[str, Any]], *, criterion: str, title: str | None = None
) -> Figure:
    """Success rate and mean recovery per generation; ValueError for an unknown criterion."""
    if criterion not in _CRITERIA:
        raise ValueError(f"unknown criterion {criterion!r}; expected one of {list(_CRITERIA)}")
    figure = new_figure()
    figure.suptitle(title or f"Evolution — criterion {criterion.replace('_', ' ')}", fontsize=10)
    if not generations:
        figure.text(0.5, 0.5, "no generation yet", ha="center", va="center", fontsize=16)
        return figure
    rate_ax, recovery_ax = figure.subplots(2, 1, sharex=True)
    unit = str(generations[0].get("recovery_unit") or "s or episodes")
    _fitness_panel(rate_ax, generations, "success_rate", "success rate (%)",
                   criterion == "success_rate")  # fmt: skip
    _fitness_panel(recovery_ax, generations, "mean_recovery", f"mean recovery ({unit})",
                   criterion == "recovery_time")  # fmt: skip
    rate_ax.set_ylim(-2, 102)
    recovery_ax.set_xlabel("generation")
    return figure


_BUILDERS: dict[str, Callable[[Mapping[str, Any]], Figure]] = {
    "stability_map": stability_map_figure,
    "step_sweep": step_sweep_figure,
    "ablation": ablation_figure,
    "trajectory": trajectory_figure,
}
