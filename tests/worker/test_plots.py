"""worker.plots: every figure renders a real 900 × 600 PNG and a valid SVG from real typed
results.

The inputs are built from small real simulations (5 × 5 starts, t_max 5 s, 10 episodes), passed
through JSON, as the service stores them, and parsed into their models (:mod:`worker.analyses`,
:mod:`worker.results`).
"""

from __future__ import annotations

import ast
import functools
import json
import struct
import xml.etree.ElementTree as ET
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from io import BytesIO
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.image import imread

import sim
from worker import plots
from worker.analyses import AnalysisResult, analysis_result
from worker.analyses.stability_map import StabilityMapResult
from worker.analyses.step_sweep import StepSweepResult
from worker.analyses.trajectory import TrajectoryResult
from worker.fitness import Fitness
from worker.results import GenerationStats

GRID = sim.Grid(angles=sim.Axis(60.0, 80.0, 5), stiffness=sim.Axis(10_000.0, 40_000.0, 5))
SCENARIO = sim.Scenario(t_max=5.0)
RULES = sim.Rules(max_episodes=10)
GENOME = [0, 1, 0, 0.927211, 0.3963, 0, 1, 1, 0.0400397, 0.718711]
Result = dict[str, Any]  # a result as JSON, before it is parsed


# --- building real results ------------------------------------------------------------------


def _jsonable(value: Any) -> Any:
    return json.loads(json.dumps(value, default=lambda a: np.asarray(a).tolist()))


def _evaluate(
    mode: str, genome: tuple[float, ...] | None = tuple(GENOME), *,
    scenario: sim.Scenario = SCENARIO, adapt: str = "both",
) -> sim.Evaluation:  # fmt: skip
    """One real evaluation over GRID (cached: several results share evaluations)."""
    return _cached_evaluate(mode, genome, scenario, adapt)


@functools.cache
def _cached_evaluate(
    mode: str, genome: tuple[float, ...] | None, scenario: sim.Scenario, adapt: str
) -> sim.Evaluation:
    return sim.evaluate(genome, mode, grid=GRID, scenario=scenario, adapt=adapt, rules=RULES)


def _common(kind: str, mode: str, scenario: sim.Scenario = SCENARIO) -> Result:
    online = mode == "online"
    return {
        "kind": kind,
        "mode": mode,
        "genome": GENOME,
        "rendering": sim.genome.render(np.array(GENOME)),
        "recovery_unit": "seconds" if online else "episodes",
        "recovery_cap": scenario.t_max if online else float(RULES.max_episodes),
        "grid": {"angles": GRID.angles.values(), "stiffness": GRID.stiffness.values()},
        "scenario": {
            "t_max": scenario.t_max,
            "dt": scenario.dt,
            "step_height": scenario.step_height,
            "step_time": scenario.step_time,
        },
    }


def stability_map(mode: str) -> Result:
    ev, base = _evaluate(mode), _evaluate(mode, None)
    return _jsonable(
        _common("stability_map", mode)
        | {
            "success": ev.success[0],
            "recovery": ev.recovery[0],
            "final_alpha": ev.alpha[0],
            "final_k": ev.k[0],
            "success_rate": ev.success_rate[0],
            "mean_recovery": ev.mean_recovery[0],
            "baseline_success": base.success[0],
            "baseline_success_rate": base.success_rate[0],
            "baseline_mean_recovery": base.mean_recovery[0],
        }
    )


def step_sweep(mode: str = "online") -> Result:
    heights = [-0.2, 0.0, 0.1]
    keys = ("success_rate", "mean_recovery")
    out: Result = {k: [] for k in (*keys, *(f"baseline_{k}" for k in keys))}
    for h in heights:
        scenario = sim.Scenario(t_max=5.0, step_height=h, step_time=2.5) if h else SCENARIO
        ev, base = _evaluate(mode, scenario=scenario), _evaluate(mode, None, scenario=scenario)
        for key in keys:
            out[key].append(getattr(ev, key)[0])
            out[f"baseline_{key}"].append(getattr(base, key)[0])
    return _jsonable(
        _common("step_sweep", mode) | out | {"step_heights": heights, "step_time": 2.5}
    )


def ablation(mode: str = "online") -> Result:
    variants = []
    for adapt in ("both", "angle", "stiffness", "none"):
        ev = _evaluate(mode, adapt=adapt)
        variants.append(
            {
                "adapt": adapt,
                "success": ev.success[0],
                "recovery": ev.recovery[0],
                "success_rate": ev.success_rate[0],
                "mean_recovery": ev.mean_recovery[0],
            }
        )
    return _jsonable(_common("ablation", mode) | {"variants": variants})


def trajectory(mode: str, starts: list[tuple[float, float]]) -> Result:
    runs = []
    for start in starts:
        tr = sim.trace(GENOME, start, mode, scenario=SCENARIO, rules=RULES)
        runs.append(
            {"start": list(start)}
            | {
                key: getattr(tr, key)
                for key in (
                    "apex_t",
                    "alpha",
                    "k",
                    "episode",
                    "path_t",
                    "path_x",
                    "path_y",
                    "path_episode",
                    "success",
                    "recovery",
                    "final_alpha",
                    "final_k",
                    "distance",
                )
            }
            | {"thinned": False}
        )
    base = _evaluate(mode, None)
    return _jsonable(
        _common("trajectory", mode) | {"runs": runs, "baseline_success": base.success[0]}
    )


@functools.cache
def generations(count: int) -> list[GenerationStats]:
    """Real generation summaries: each 'generation' is 4 real genomes evaluated online."""
    rng = np.random.default_rng(3)
    out = []
    for number in range(count):
        genomes = np.empty((4, 10))
        genomes[:, [0, 1, 2, 5, 6, 7]] = rng.integers(0, 2, size=(4, 6))
        genomes[:, [3, 4, 8, 9]] = rng.uniform(0.01, 0.99, size=(4, 4))
        genomes[0] = GENOME
        ev = sim.evaluate(genomes, "online", grid=GRID, scenario=SCENARIO)
        fitness = Fitness(ev.success_rate, ev.mean_recovery)
        best = int(np.argmax(ev.success_rate))
        stats = GenerationStats.of(number, genomes, fitness, best).to_dict()
        out.append(GenerationStats.from_dict(_jsonable(stats)))
    return out


# --- decoding what was rendered -------------------------------------------------------------


def png_size(png: bytes) -> tuple[int, int]:
    """(width, height) from the IHDR chunk, checking the PNG signature and chunk order."""
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    length, chunk = struct.unpack(">I4s", png[8:16])
    assert (length, chunk) == (13, b"IHDR")
    width, height = struct.unpack(">II", png[16:24])
    return int(width), int(height)


def pixels(png: bytes) -> np.ndarray:
    """RGB in [0, 1], shape (HEIGHT_PX, WIDTH_PX, 3), row 0 at the top."""
    return np.asarray(imread(BytesIO(png), format="png"))[..., :3]


def count_color(image: np.ndarray, color: str, tol: float = 0.02) -> int:
    return int((np.abs(image - np.array(to_rgb(color))).max(axis=-1) <= tol).sum())


def at_data(figure: Figure, image: np.ndarray, axes_index: int, x: float, y: float) -> np.ndarray:
    """The pixel under data point (x, y) of the figure's axes (after it was rendered)."""
    px, py = figure.axes[axes_index].transData.transform((x, y))
    return image[round(float(plots.HEIGHT_PX - py)), round(float(px))]


# --- one real result of each kind, built and rendered once ----------------------------------

BUILDERS: dict[str, Callable[[], Any]] = {
    "map_online": lambda: stability_map("online"),
    "map_offline": lambda: stability_map("offline"),
    "step_sweep": step_sweep,
    "ablation": ablation,
    "trajectory_online": lambda: trajectory("online", [(70.0, 26_000.0), (65.0, 10_000.0)]),
    "trajectory_offline_one": lambda: trajectory("offline", [(65.0, 10_000.0)]),
    "trajectory_offline_two": lambda: trajectory("offline", [(65.0, 10_000.0), (60, 10_000.0)]),
}
ALL_FIGURES = [*BUILDERS, "fitness_0", "fitness_1", "fitness_3"]


@functools.cache
def result(name: str) -> AnalysisResult:
    return analysis_result(BUILDERS[name]())


def stability_map_result(name: str) -> StabilityMapResult:
    found = result(name)
    assert isinstance(found, StabilityMapResult)
    return found


def trajectory_result(name: str) -> TrajectoryResult:
    found = result(name)
    assert isinstance(found, TrajectoryResult)
    return found


@functools.cache
def rendered(name: str) -> tuple[Figure, bytes]:
    """The figure of ``name`` and its PNG (rendering also lays the figure out)."""
    if name.startswith("fitness"):
        count = int(name.rsplit("_", 1)[1])
        figure = plots.fitness_figure(generations(count), criterion="success_rate")
    else:
        figure = plots.analysis_figure(result(name))
    return figure, plots.render(figure)


# --- tests ----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ALL_FIGURES)
def test_png_is_900_by_600_and_not_blank(name: str) -> None:
    png = rendered(name)[1]
    assert png_size(png) == (plots.WIDTH_PX, plots.HEIGHT_PX) == (900, 600)
    image = pixels(png)
    assert image.shape == (600, 900, 3)
    rgb = np.round(image * 255).astype(np.int32)
    distinct = np.unique(rgb[..., 0] << 16 | rgb[..., 1] << 8 | rgb[..., 2]).size
    assert distinct > (10 if name == "fitness_0" else 100), distinct
    assert image.std() > 0.02


@pytest.mark.parametrize("name", ["map_online", "trajectory_offline_two"])
def test_svg_parses_with_an_svg_root(name: str) -> None:
    svg = plots.render(rendered(name)[0], plots.PlotFormat.SVG)
    root = ET.fromstring(svg)
    assert root.tag in ("svg", "{http://www.w3.org/2000/svg}svg")
    assert len(list(root.iter())) > 50


def test_plot_shortcuts_render_the_same_figures() -> None:
    svg = plots.analysis_plot(result("step_sweep"), "svg")
    assert svg.lstrip().startswith(b"<?xml") and b"<svg" in svg
    assert png_size(plots.analysis_plot(result("ablation"))) == (900, 600)
    svg = plots.fitness_plot(generations(1), criterion="recovery_time", title="run 7", fmt="svg")
    assert ET.fromstring(svg).tag.endswith("svg") and b"run 7" in svg


def test_stability_map_greys_failed_starts_and_darkens_quick_ones() -> None:
    data = stability_map_result("map_online")
    success, recovery = np.array(data.success), np.array(data.recovery)
    assert success.any() and (~success).any()  # the data must have both for the test to mean much
    figure, png = rendered("map_online")
    image = pixels(png)
    angles, stiffness = data.grid.angles, np.array(data.grid.stiffness) / 1000
    grey = np.array(to_rgb(plots.FAILED_COLOR))
    for i, j in np.argwhere(~success):  # the legend is outside the axes: every cell is visible
        assert np.abs(at_data(figure, image, 0, angles[i], stiffness[j]) - grey).max() < 0.02
    quick, slow = (
        np.unravel_index(f(np.where(success, recovery, np.nan)), success.shape)
        for f in (np.nanargmin, np.nanargmax)
    )
    quick_px = at_data(figure, image, 0, angles[quick[0]], stiffness[quick[1]])
    slow_px = at_data(figure, image, 0, angles[slow[0]], stiffness[slow[1]])
    assert recovery[quick] < recovery[slow]
    assert quick_px.sum() < slow_px.sum() - 0.3  # darker = quicker
    assert np.abs(quick_px - grey).max() > 0.1 and np.abs(slow_px - grey).max() > 0.1


def in_axes(figure: Figure, image: np.ndarray) -> np.ndarray:
    """The pixels inside the figure's first axes, 3 px off its frame (after it was rendered)."""
    box = figure.axes[0].get_window_extent()
    top, bottom = round(plots.HEIGHT_PX - box.y1) + 3, round(plots.HEIGHT_PX - box.y0) - 3
    return image[top:bottom, round(box.x0) + 3 : round(box.x1) - 3]


def test_grey_and_outline_follow_the_data() -> None:
    data = stability_map_result("map_offline")
    failed = (~np.array(data.success)).sum()
    figure, png = rendered("map_offline")
    image = in_axes(figure, pixels(png))
    grey = count_color(image, plots.FAILED_COLOR)
    assert grey > 1000 * failed
    assert count_color(image, plots.BASELINE_EDGE_COLOR) > 200  # the 'J' curve is outlined
    everywhere = np.ones_like(data.success, bool).tolist()
    all_ok = data.model_copy(update={"success": everywhere, "baseline_success": [
        [False] * len(row) for row in everywhere]})  # fmt: skip
    figure = plots.analysis_figure(all_ok)
    image = in_axes(figure, pixels(plots.render(figure)))
    assert count_color(image, plots.FAILED_COLOR) == 0
    assert count_color(image, plots.BASELINE_EDGE_COLOR) == 0


def test_ablation_draws_one_map_per_variant_on_one_scale() -> None:
    figure = rendered("ablation")[0]
    maps = [ax for ax in figure.axes if ax.collections and ax.get_title()]
    assert len(maps) == 4
    assert "no adaptation" in maps[3].get_title()
    norms = {(m.norm.vmin, m.norm.vmax) for ax in maps for m in ax.collections[:1]}
    assert norms == {(0.0, SCENARIO.t_max)}


def test_trajectory_draws_every_run_from_its_start() -> None:
    data = trajectory_result("trajectory_online")
    figure, png = rendered("trajectory_online")
    left = figure.axes[0]
    lines = [line for line in left.get_lines() if line.get_marker() == "."]
    assert len(lines) == len(data.runs)
    for line, run in zip(lines, data.runs, strict=True):
        xs, ys = line.get_data()
        assert (xs[0], ys[0]) == pytest.approx((run.start[0], run.start[1] / 1000))
        assert (xs[-1], ys[-1]) == pytest.approx((run.final_alpha, run.final_k / 1000))
        assert len(xs) >= len(run.alpha) + 1
    assert count_color(pixels(png), plots.STABLE_COLOR) > 500  # the non-adapting stable starts


def test_offline_episodes_follow_each_other_along_x() -> None:
    episodes = set(trajectory_result("trajectory_offline_one").runs[0].path_episode)
    assert len(episodes) > 1  # this start fails before it recovers
    figure = rendered("trajectory_offline_one")[0]
    paths = [line for line in figure.axes[1].get_lines() if line.get_linestyle() == "-"]
    body = [line for line in paths if line.get_gid() != "ground"]
    assert len(body) == len(episodes)
    starts = [float(line.get_xdata()[0]) for line in body]
    assert starts == sorted(starts) and starts[-1] > starts[0]
    assert len(figure.axes) == 3  # left, right and the episode colour bar (no long legend)


def test_fitness_marks_the_optimised_criterion_and_handles_few_generations() -> None:
    gens = generations(1)
    figure = plots.fitness_figure(gens, criterion="recovery_time")
    rate_ax, recovery_ax = figure.axes
    assert "optimised" in recovery_ax.get_title() and "optimised" not in rate_ax.get_title()
    best = rate_ax.get_lines()[0].get_ydata()
    assert list(best) == [gens[0].best_success_rate]
    assert recovery_ax.get_ylabel() == "mean recovery (s or episodes)"
    unit = plots.fitness_figure(gens, criterion="recovery_time", recovery_unit="seconds")
    assert unit.axes[1].get_ylabel() == "mean recovery (seconds)"
    empty = plots.fitness_figure([], criterion="success_rate", title="nothing")
    assert empty.get_suptitle() == "nothing" and not empty.axes
    assert any(text.get_text() == "no generation yet" for text in rendered("fitness_0")[0].texts)


def test_the_map_shows_the_results_own_values() -> None:
    ev = _evaluate("online")
    mesh = rendered("map_online")[0].axes[0].collections[0]
    shown = mesh.get_array()
    assert np.array_equal(np.ma.getdata(shown).reshape(5, 5).T, ev.recovery[0])
    assert np.array_equal(np.ma.getmaskarray(shown).reshape(5, 5).T, ~ev.success[0])


def test_figures_render_in_threads_as_they_do_alone() -> None:
    alone = rendered("map_online")[1]
    with ThreadPoolExecutor(max_workers=2) as pool:
        both = list(pool.map(lambda _: plots.analysis_plot(result("map_online")), range(2)))
    assert both == [alone, alone]


def test_bad_kind_format_and_criterion_raise_value_error() -> None:
    with pytest.raises(ValueError, match="histogram"):  # no typed result has an unknown kind
        analysis_result(BUILDERS["map_online"]() | {"kind": "histogram"})
    with pytest.raises(ValueError):
        plots.render(plots.fitness_figure([], criterion="success_rate"), "jpeg")
    with pytest.raises(ValueError, match="criterion"):
        plots.fitness_figure(generations(1), criterion="distance")


@pytest.mark.parametrize("module", sorted(Path(plots.__file__).parent.glob("*.py")))
def test_the_package_never_imports_pyplot(module: Path) -> None:
    tree = ast.parse(module.read_text())
    modules = [
        alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.Import)
        for alias in node.names
    ]
    modules += [
        f"{node.module}.{alias.name}"
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom)
        for alias in node.names
    ]
    declarations = ("__init__.py", "formats.py")  # the package's light parts: no figure
    assert module.name in declarations or any(name.startswith("matplotlib") for name in modules)
    assert not [name for name in modules if "pyplot" in name]


def test_step_sweeps_draw_each_rule_set_and_the_baseline_once() -> None:
    sweep = result("step_sweep")
    assert isinstance(sweep, StepSweepResult)
    other = sweep.model_copy(update={"success_rate": [r / 2 for r in sweep.success_rate]})
    figure = plots.step_sweeps_figure([("first", sweep), ("second", other)], "two rule sets")
    assert png_size(plots.render(figure)) == (900, 600)
    rate_ax, recovery_ax = figure.axes
    order = np.argsort(sweep.step_heights)
    curves = [line for line in rate_ax.get_lines() if not str(line.get_label()).startswith("_")]
    drawn = {line.get_label(): list(line.get_ydata()) for line in curves}
    assert set(drawn) == {"first", "second", "non-adapting"}
    assert drawn["second"] == list(np.array(other.success_rate)[order])
    assert drawn["non-adapting"] == list(np.array(sweep.baseline_success_rate)[order])
    assert len([x for x in recovery_ax.get_lines() if x.get_marker() in ("o", "s")]) == 3
    with pytest.raises(ValueError, match="no step sweep"):
        plots.step_sweeps_figure([], "none")
