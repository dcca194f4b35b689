"""A study's two figures (worker.plots.studies): real PNG and SVG, every run and each group's
median drawn in the group's colour, the boxes over the runs' final figures."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from io import BytesIO

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.image import imread
from matplotlib.lines import Line2D

from worker import plots
from worker.plots.studies import MEDIAN_WIDTH, group_colors, median_curve
from worker.replicates import GroupRuns, RunCurve
from worker.results import GenerationStats

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def generation(g: int, success: float, recovery: float) -> GenerationStats:
    return GenerationStats(
        generation=g, best_genome=[0.5] * 10, best_success_rate=success,
        best_mean_recovery=recovery, mean_success_rate=success / 2,
        median_success_rate=success / 2, mean_mean_recovery=recovery * 2,
        median_mean_recovery=recovery * 2,
    )  # fmt: skip


#: group label -> per run, per generation (success %, recovery)
RUNS = {
    "body.mass=70.0": [
        [(25.0, 4.0), (50.0, 3.0), (50.0, 3.0)],
        [(37.5, 3.5), (37.5, 2.0), (62.5, 2.5)],
        [(12.5, 5.0), (75.0, 2.0), (75.0, 2.0)],
    ],
    "body.mass=90.0": [
        [(50.0, 2.0), (87.5, 1.5), (87.5, 1.5)],
        [(62.5, 1.0), (62.5, 1.0), (100.0, 1.0)],
    ],
}


def groups() -> list[GroupRuns]:
    built = []
    for label, runs in RUNS.items():
        curves = tuple(
            RunCurve.of([generation(g, *f) for g, f in enumerate(run)], "success_rate")
            for run in runs
        )
        built.append(
            GroupRuns(label=label, curves=curves,
                      success_rate=np.array([c.success_rate[-1] for c in curves]),
                      mean_recovery=np.array([c.mean_recovery[-1] for c in curves]))
        )  # fmt: skip
    return built


def figure(name: str, source: list[GroupRuns] | None = None, **options: object) -> Figure:
    build = plots.study_curves_figure if name == "curves" else plots.study_boxes_figure
    settings = {"criterion": "success_rate", "recovery_unit": "episodes", "title": "mass"}
    return build(groups() if source is None else source, **(settings | options))  # type: ignore[arg-type]


@pytest.mark.parametrize("name", ["curves", "boxes"])
def test_png_is_real(name: str) -> None:
    png = plots.study_plot(name, groups(), criterion="success_rate", recovery_unit="episodes",
                           title="mass study")  # fmt: skip
    assert png.startswith(PNG_MAGIC)
    image = imread(BytesIO(png), format="png")
    assert image.shape[:2] == (plots.HEIGHT_PX, plots.WIDTH_PX)
    assert image[..., :3].std() > 0.02  # not blank


@pytest.mark.parametrize("name", ["curves", "boxes"])
def test_svg_is_real(name: str) -> None:
    svg = plots.study_plot(name, groups(), criterion="recovery_time", recovery_unit="seconds",
                           title="mass study", fmt="svg")  # fmt: skip
    root = ET.fromstring(svg)
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    assert len(list(root.iter())) > 50
    assert b"mean recovery (seconds)" in svg and b"mass study" in svg


#: The medians of the best so far per generation, worked by hand: (success %, recovery) per
#: group. Mass 70's second run ties on 37.5 % in generation 1: the lower recovery, 2.0, wins.
MEDIANS = {
    "body.mass=70.0": ([25.0, 50.0, 62.5], [4.0, 2.0, 2.5]),
    "body.mass=90.0": ([56.25, 75.0, 93.75], [1.5, 1.25, 1.25]),
}


def ydata(line: Line2D) -> list[float]:
    return [float(y) for y in np.asarray(line.get_ydata())]


def lines(ax: Axes, gid: str) -> list[Line2D]:
    return [line for line in ax.get_lines() if line.get_gid() == gid]


def test_curves_draw_every_run_and_bold_medians_in_group_colours() -> None:
    rate_ax, recovery_ax = figure("curves").axes
    colors = group_colors(2)
    for k, ax in enumerate((rate_ax, recovery_ax)):
        runs, medians = lines(ax, "run"), lines(ax, "median")
        assert len(runs) == 5 and len(medians) == 2
        for median, expected, color in zip(medians, MEDIANS.values(), colors, strict=True):
            assert median.get_linewidth() == MEDIAN_WIDTH > runs[0].get_linewidth()
            assert to_rgba(median.get_color()) == to_rgba(color)
            assert ydata(median) == expected[k]
            assert np.asarray(median.get_xdata()).tolist() == [0, 1, 2]
        assert [to_rgba(r.get_color()) for r in runs] == [to_rgba(colors[0])] * 3 + [
            to_rgba(colors[1])
        ] * 2
    assert ydata(lines(recovery_ax, "run")[1]) == [3.5, 2.0, 2.5]
    assert rate_ax.get_ylabel() == "success rate (%)"
    assert recovery_ax.get_ylabel() == "mean recovery (episodes)"
    assert recovery_ax.get_xlabel() == "generation"
    assert "optimised" in rate_ax.get_title() and "optimised" not in recovery_ax.get_title()
    legend = rate_ax.get_legend()
    assert legend is not None and legend.get_texts()[0].get_text() == "body.mass=70.0 (median of 3)"


def test_boxes_one_per_group_with_every_run_as_a_point() -> None:
    drawn = figure("boxes", criterion="recovery_time", recovery_unit=None)
    rate_ax, recovery_ax = drawn.axes
    for ax, name in ((rate_ax, "success_rate"), (recovery_ax, "mean_recovery")):
        points = [c for c in ax.collections if c.get_gid() == "runs"]
        assert len(points) == 2
        for collection, group in zip(points, groups(), strict=True):
            shown = np.asarray(collection.get_offsets())[:, 1]
            assert shown.tolist() == getattr(group, name).tolist()
        medians = [ydata(line)[0] for line in lines(ax, "median")]
        assert medians == [float(np.median(getattr(g, name))) for g in groups()]
        assert [t.get_text() for t in ax.get_xticklabels()] == list(RUNS)
    assert recovery_ax.get_ylabel() == "mean recovery (s or episodes)"
    assert "optimised" in recovery_ax.get_title() and "optimised" not in rate_ax.get_title()


def test_no_finished_run_and_unequal_lengths() -> None:
    empty = [GroupRuns("a", (), np.array([]), np.array([]))]
    for name in ("curves", "boxes"):
        drawn = figure(name, empty)
        assert not drawn.axes and drawn.texts[-1].get_text() == "no finished run yet"
        assert plots.render(drawn).startswith(PNG_MAGIC)
    short = RunCurve(np.array([0]), np.array([10.0]), np.array([1.0]))
    long = RunCurve(np.array([0, 1]), np.array([20.0, 40.0]), np.array([1.0, 1.0]))
    x, medians = median_curve([short, long], "success_rate")
    assert x.tolist() == [0, 1] and medians.tolist() == [15.0, 40.0]


def test_an_unknown_figure_is_refused() -> None:
    with pytest.raises(ValueError, match="violin"):
        plots.study_plot("violin", groups(), criterion=None, recovery_unit=None, title="x")


def test_many_groups_are_drawn_by_index() -> None:
    many = [GroupRuns(f"seed-free group {i}", groups()[0].curves, groups()[0].success_rate,
                      groups()[0].mean_recovery) for i in range(30)]  # fmt: skip
    curves = figure("curves", many)
    assert curves.axes[0].get_legend() is None
    assert "30 groups" in curves.get_suptitle()
    ticks = [t.get_text() for t in figure("boxes", many).axes[0].get_xticklabels()]
    assert len(ticks) == 30 and ticks[0] == "0" and "" in ticks and "group" not in "".join(ticks)
    assert plots.render(curves).startswith(PNG_MAGIC)
