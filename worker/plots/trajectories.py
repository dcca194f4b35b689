"""Trajectories (:class:`~worker.analyses.trajectory.TrajectoryResult`, paper Fig. 9, 13, 14, 17).

Left, each run's path through (α, k) — the start, then the parameters after every apex update —
over the non-adapting stability map (stable starts yellow, unstable light grey); circle = start,
star = end, one colour per run. Right, the body path y against x (m) with the ground; offline,
the episodes one after the other along x (each starts where the previous one fell), coloured by
episode on a colour bar when there is one run, else by run with each fall marked ×.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.colors import ListedColormap, Normalize
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

import sim
from worker.analyses.trajectory import TrajectoryResult, TrajectoryRun
from worker.plots.common import (
    STABLE_COLOR,
    UNSTABLE_COLOR,
    bools,
    floats,
    grid_edges,
    is_offline,
    label_map_axes,
    new_figure,
    suptitle,
)


def _run_colors(n: int) -> list[Any]:
    """Distinct colours for n runs: tab10 without its grey and olive, then a sampled rainbow."""
    tab = colormaps["tab10"]
    base = [tab(i) for i in (0, 1, 2, 3, 4, 5, 6, 9)]
    if n <= len(base):
        return base[:n]
    return [colormaps["turbo"](x) for x in np.linspace(0.05, 0.95, n)]


def _parameter_path(run: TrajectoryRun) -> tuple[np.ndarray, np.ndarray]:
    """α (deg) and k (kN/m): the start, every apex update, and the final parameters."""
    start = floats(run.start)
    alpha = np.concatenate([[start[0]], floats(run.alpha)])
    k = np.concatenate([[start[1]], floats(run.k)])
    end = (run.final_alpha, run.final_k)
    if (alpha[-1], k[-1]) != end:
        alpha, k = np.append(alpha, end[0]), np.append(k, end[1])
    return alpha, k / 1000.0


def _run_label(run: TrajectoryRun, offline: bool) -> str:
    """'(65.0°, 10.0 kN/m): stable after 4.99 s' (online) or '… after 2 failed episodes'."""
    start = floats(run.start)
    if not run.success:
        outcome = "failed"
    elif offline:
        outcome = f"stable after {run.recovery:g} failed episodes"
    else:
        outcome = f"stable after {run.recovery:.2f} s"
    return f"({start[0]:.1f}°, {start[1] / 1000:.1f} kN/m): {outcome}"


def _draw_parameter_paths(ax: Axes, result: TrajectoryResult, colors: list[Any]) -> None:
    edges = grid_edges(result)
    cells = bools(result.baseline_success).astype(float).T
    shading = ListedColormap([UNSTABLE_COLOR, STABLE_COLOR])
    ax.pcolormesh(edges[0], edges[1], cells, cmap=shading, vmin=0, vmax=1, zorder=0)
    label_runs = len(result.runs) <= 8
    for run, color in zip(result.runs, colors, strict=True):
        alpha, k = _parameter_path(run)
        label = _run_label(run, is_offline(result)) if label_runs else None
        ax.plot(alpha, k, "-", color=color, linewidth=1.3, marker=".", markersize=4, label=label)
        ax.plot(alpha[0], k[0], "o", color=color, markersize=8, markeredgecolor="black")
        ax.plot(alpha[-1], k[-1], "*", color=color, markersize=13, markeredgecolor="black")
    handles, _ = ax.get_legend_handles_labels()
    handles += [
        Line2D([], [], marker="o", linestyle="", color="0.5", markeredgecolor="k", label="start"),
        Line2D([], [], marker="*", linestyle="", color="0.5", markeredgecolor="k", label="end"),
        Patch(facecolor=STABLE_COLOR, label="non-adapting stable start"),
    ]
    figure = ax.get_figure()
    if isinstance(figure, Figure):  # below the axes: the legend hides no part of a path
        figure.legend(handles=handles, loc="outside lower center", ncols=3, fontsize=7)
    label_map_axes(ax)
    ax.set_title("α–k after every apex update, over the non-adapting map", fontsize=9)


def _episode_segments(run: TrajectoryRun) -> list[tuple[int, np.ndarray, np.ndarray, np.ndarray]]:
    """(episode, t, x, y) of each episode, x offset so that each starts where the last ended."""
    t, x, y = floats(run.path_t), floats(run.path_x), floats(run.path_y)
    episode = np.asarray(run.path_episode, dtype=int)
    segments, offset = [], 0.0
    for number in np.unique(episode):
        pick = episode == number
        xs = x[pick] + offset
        segments.append((int(number), t[pick], xs, y[pick]))
        offset = float(xs[-1]) if xs.size else offset
    return segments


def _draw_ground(ax: Axes, t: np.ndarray, x: np.ndarray, scenario: sim.Scenario) -> None:
    """The ground under the path: at 0, then at step_height from step_time (s) on."""
    ground = np.where(t >= scenario.step_time, float(scenario.step_height), 0.0)
    ax.plot(x, ground, color="0.45", linewidth=0.8, zorder=0, gid="ground")


def _draw_body_paths(ax: Axes, result: TrajectoryResult, colors: list[Any]) -> None:
    offline, runs = is_offline(result), result.runs
    figure = ax.get_figure()
    for run, color in zip(runs, colors, strict=True):
        segments = _episode_segments(run)
        by_episode = offline and len(runs) == 1 and len(segments) > 1
        norm = Normalize(1, max(2, segments[-1][0])) if segments else Normalize(1, 2)
        for number, t, x, y in segments:
            line_color = colormaps["viridis"](norm(number)) if by_episode else color
            ax.plot(x, y, color=line_color, linewidth=1.0)
            _draw_ground(ax, t, x, result.scenario)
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


def trajectory_figure(result: TrajectoryResult) -> Figure:
    """α–k paths over the non-adapting map (left) and the body paths (right)."""
    figure = new_figure()
    left, right = figure.subplots(1, 2, width_ratios=[3, 2])
    colors = _run_colors(len(result.runs))
    _draw_parameter_paths(left, result, colors)
    _draw_body_paths(right, result, colors)
    if not result.runs:
        right.text(0.5, 0.5, "no runs", ha="center", va="center", transform=right.transAxes)
    suptitle(figure, "Trajectories", result)
    return figure
