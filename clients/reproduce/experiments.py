"""The experiments of the reproduction of Walker & Hauser 2019 on slipevo (``slipevo reproduce``).

:func:`run_experiments` runs every part below with one :class:`Config` and writes their figures
as PNG; :func:`clients.reproduce.reproduce` adds the claims and the report.

| part         | paper               | what runs                                                  |
|--------------|---------------------|------------------------------------------------------------|
| baseline     | Fig. 2              | the non-adapting stability map (offline units: episodes)   |
| evolution    | Table 1, Fig. 10    | the GA per mode × criterion × seed                         |
| maps         | Fig. 10             | the best rule set of each mode over the grid               |
| ablation     | Fig. 12             | the best online rule set with α only, k only, neither      |
| trajectories | Fig. 9, 13          | α–k of the best online rule set from a few starts          |
| step         | Fig. 14             | offline vs online best from (69°, 26 kN/m), step −2.5 m    |
| step sweep   | Fig. 15, 16         | the best online rule set vs non-adapting per step height   |

Every step is at half of ``t_max``. Grid evaluations go through ``runner_for(workers)`` and the
GA through ``evaluator_for(settings, workers)``, so ``workers="ray"`` runs everything on Ray.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from matplotlib import image
from pydantic import BaseModel

import sim
from clients.reproduce.results import (
    AblationPart,
    BaselinePart,
    GARun,
    MapPart,
    Maps,
    PaperGrid,
    RunGeneration,
    StepPart,
    SweepPart,
    TrajectoryPart,
)
from worker import plots
from worker.analyses import AnalysisKind, AnalysisResult, AnalysisSpec, run_analysis
from worker.fitness import Criterion
from worker.ga import evolve
from worker.operators import rank
from worker.results import StabilityMapResult
from worker.run import Workers, best_record, evaluator_for, runner_for
from worker.runners import LaneRunner
from worker.settings import EvolutionSettings

MODES = (sim.Mode.OFFLINE, sim.Mode.ONLINE)
CRITERIA = (Criterion.SUCCESS_RATE, Criterion.RECOVERY_TIME)
PAPER_START = (69.0, 26_000.0)  # deg, N/m: the start of the paper's Fig. 14
PAPER_STEP = -2.5  # m: the step of Fig. 14
STEP_HEIGHTS = (-2.5, -2.0, -1.5, -1.0, -0.5, -0.25, 0.0, 0.1, 0.2, 0.3)  # m
FIGURES = "reproduction"  # the figures' folder inside the output folder
REPORT = "REPRODUCTION.md"
Log = Callable[[str], None]
Part = TypeVar("Part", bound=BaseModel)


@dataclass(frozen=True)
class Config:
    """One reproduction's settings.

    setting: a name for the report (quick, full, …); grid: the start grid of every map and GA
    run; t_max: s, every run's time limit (steps are at t_max / 2); population, generations and
    seeds: of each GA run (one run per mode × criterion × seed); step_heights: m, of the step
    sweep; paper_baseline: also evaluate the non-adapting model on SPEC's 40 × 40 grid at 100 s
    (cheap) when ``grid`` or ``t_max`` differ from it.
    """

    setting: str
    grid: sim.Grid = field(default_factory=sim.Grid)
    t_max: float = 100.0
    population: int = 50
    generations: int = 100
    seeds: tuple[int, ...] = (1, 2, 3)
    step_heights: tuple[float, ...] = STEP_HEIGHTS
    paper_baseline: bool = True

    def scenario(self, step_height: float = 0.0) -> sim.Scenario:
        """Every run's scenario: t_max s, a step of ``step_height`` m at t_max / 2."""
        return sim.Scenario(t_max=self.t_max, step_height=step_height, step_time=self.t_max / 2)

    def settings(self, mode: sim.Mode, criterion: Criterion, seed: int) -> EvolutionSettings:
        """The settings of one GA run (flat ground)."""
        return EvolutionSettings(
            mode=mode,
            criterion=criterion,
            generations=self.generations,
            population=self.population,
            seed=seed,
            grid=self.grid,
            scenario=self.scenario(),
        )

    @property
    def is_paper_scale(self) -> bool:
        """Whether the grid and t_max are SPEC's defaults."""
        return self.grid == sim.Grid() and self.t_max == sim.Scenario().t_max

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return asdict(self)


def quick_config(seeds: int = 1) -> Config:
    """Reduced settings (about 5–8 min on 2 busy cores): 16 × 16 grid over SPEC's ranges,
    t_max 40 s, population 20, 12 generations, seeds 1 … ``seeds``."""
    grid = sim.Grid(angles=sim.Axis(20.0, 90.0, 16), stiffness=sim.Axis(2_000.0, 80_000.0, 16))
    return Config(
        "quick", grid=grid, t_max=40.0, population=20, generations=12, seeds=_seeds(seeds)
    )


def full_config(seeds: int = 3) -> Config:
    """The paper's scale: 40 × 40 grid, t_max 100 s, population 50, 100 generations, seeds
    1 … ``seeds`` (the paper ran 3 per mode and criterion)."""
    return Config("full", seeds=_seeds(seeds))


def _seeds(count: int) -> tuple[int, ...]:
    if count < 1:
        raise ValueError(f"seeds must be >= 1, got {count}")
    return tuple(range(1, count + 1))


# --- timing and output ----------------------------------------------------------------------


class Timings:
    """Wall time (s) of each named part, in order."""

    def __init__(self) -> None:
        self.parts: dict[str, float] = {}

    @contextmanager
    def part(self, name: str) -> Iterator[None]:
        """Time the body as ``name`` (added to an earlier time of the same name)."""
        start = time.perf_counter()
        try:
            yield
        finally:
            self.parts[name] = self.parts.get(name, 0.0) + time.perf_counter() - start


def _save(folder: Path, name: str, png: bytes) -> str:
    """Write ``png`` as ``folder/name``; the path relative to the report (``reproduction/…``)."""
    (folder / name).write_bytes(png)
    return f"{FIGURES}/{name}"


def _stack(folder: Path, name: str, parts: list[str]) -> str:
    """The PNGs ``parts`` (paths relative to the report) one above the other as ``name``."""
    pixels = [image.imread(folder.parent / part) for part in parts]
    image.imsave(folder / name, np.concatenate(pixels, axis=0))
    return f"{FIGURES}/{name}"


def machine() -> dict[str, Any]:
    """Cores, processor, Python and the load average (1, 5, 15 min) when the run started."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return {
        "cores": os.cpu_count(),
        "processor": platform.processor() or platform.machine(),
        "system": platform.platform(terse=True),
        "python": platform.python_version(),
        "load_average": [round(x, 2) for x in load],
    }


# --- the experiments ------------------------------------------------------------------------


def analysis(runner: LaneRunner, kind: AnalysisKind, **fields: Any) -> AnalysisResult:
    """Run one :class:`AnalysisSpec` of ``kind`` with ``fields``; its result."""
    return run_analysis(AnalysisSpec(kind=kind, **fields), runner)


def figure(
    part: type[Part],
    config: Config,
    runner: LaneRunner,
    folder: Path,
    name: str,
    kind: AnalysisKind,
    **fields: Any,
) -> Part:
    """:func:`analysis` on the config's grid and flat scenario (unless ``fields`` say
    otherwise), with its figure saved as ``name``: the ``part`` (the result and ``figure``)."""
    fields = {"grid": config.grid, "scenario": config.scenario(), **fields}
    if fields.get("genome") is not None:
        fields["genome"] = tuple(fields["genome"])
    result = analysis(runner, kind, **fields)
    path = _save(folder, name, plots.analysis_plot(result))
    return part.model_validate({**dict(result), "figure": path})


def baseline_part(config: Config, runner: LaneRunner, folder: Path) -> BaselinePart:
    """The non-adapting map on the config's grid, in offline units (recovery in episodes, as the
    paper's 97), and its figures on SPEC's grid at 100 s (``paper_grid``) when asked."""
    kind = AnalysisKind.STABILITY_MAP
    result = figure(
        BaselinePart, config, runner, folder, "baseline_map.png", kind, mode=sim.Mode.OFFLINE
    )
    if config.paper_baseline and not config.is_paper_scale:
        paper = analysis(runner, AnalysisKind.STABILITY_MAP, mode=sim.Mode.OFFLINE)
        assert isinstance(paper, StabilityMapResult)
        grid = PaperGrid(
            success_rate=paper.success_rate, mean_recovery=paper.mean_recovery, grid=paper.grid
        )
        result = result.model_copy(update={"paper_grid": grid})
    return result


def ga_run(
    config: Config, mode: sim.Mode, criterion: Criterion, seed: int, workers: Workers, log: Log
) -> tuple[dict[str, Any], bytes]:
    """One GA run: the fields of its :class:`GARun` but the figure (its best record,
    per-generation stats and wall time, s), and its fitness figure (PNG)."""
    settings = config.settings(mode, criterion, seed)
    unit = sim.Mode(mode).recovery_unit
    start = time.perf_counter()

    def report(state: Any) -> None:
        stats = state.history[-1]
        log(
            f"  {mode} {criterion} seed {seed}: generation {stats.generation + 1}/"
            f"{config.generations} best {stats.best_success_rate:.2f}% "
            f"{stats.best_mean_recovery:.2f} {unit} ({time.perf_counter() - start:.0f} s)"
        )

    with evaluator_for(settings, workers) as evaluator:
        final = evolve(settings, evaluator, on_generation=report)
    wall_s = time.perf_counter() - start
    history = [RunGeneration(**dict(s), recovery_unit=unit) for s in final.history]
    title = f"Evolution — {mode}, criterion {criterion}, seed {seed}"
    png = plots.fitness_plot(history, criterion=criterion, title=title, recovery_unit=unit)
    run = {"mode": mode, "criterion": criterion, "seed": seed, "wall_s": wall_s,
           "best": best_record(settings, final), "history": history}  # fmt: skip
    return run, png


def evolution_part(config: Config, workers: Workers, folder: Path, log: Log) -> list[GARun]:
    """Every GA run (mode × criterion × seed), each with its fitness figure."""
    runs = []
    for mode in MODES:
        for criterion in CRITERIA:
            for seed in config.seeds:
                run, png = ga_run(config, mode, criterion, seed, workers, log)
                suffix = "" if seed == config.seeds[0] else f"_s{seed}"
                path = _save(folder, f"fitness_{mode}_{criterion}{suffix}.png", png)
                runs.append(GARun(**run, figure=path))
    return runs


def best_of(runs: list[GARun], mode: sim.Mode) -> GARun:
    """The run of ``mode`` whose best rule set has the highest success rate (ties: lower mean
    recovery, then the earlier run)."""
    mine = [run for run in runs if run.mode == mode]
    success = np.array([run.best.success_rate for run in mine])
    recovery = np.array([run.best.mean_recovery for run in mine])
    return mine[int(rank(success, recovery, criterion=Criterion.SUCCESS_RATE)[0])]


def map_part(
    config: Config, runner: LaneRunner, genome: list[float], mode: sim.Mode, folder: Path
) -> MapPart:
    """The stability map of ``genome`` (with the non-adapting region), figure map_MODE_best."""
    kind, name = AnalysisKind.STABILITY_MAP, f"map_{mode}_best.png"
    return figure(MapPart, config, runner, folder, name, kind, mode=mode, genome=genome)


def ablation_part(
    config: Config, runner: LaneRunner, genome: list[float], folder: Path
) -> AblationPart:
    """The best online rule set with both halves, α only, k only and neither."""
    online = {"mode": sim.Mode.ONLINE, "genome": genome}
    kind = AnalysisKind.ABLATION
    return figure(AblationPart, config, runner, folder, "ablation_online.png", kind, **online)


def trajectory_starts(best_map: StabilityMapResult) -> list[tuple[float, float]]:
    """(deg, N/m): the paper's start, the lowest-angle and the middle start that only the rule
    set stabilises, and the middle start it fails from (those that exist)."""
    angles, stiffness = best_map.grid.angles, best_map.grid.stiffness
    success, base = np.array(best_map.success), np.array(best_map.baseline_success)
    gained, failed = np.argwhere(success & ~base), np.argwhere(~success)
    picks = [gained[0], gained[len(gained) // 2]] if len(gained) else []
    picks += [failed[len(failed) // 2]] if len(failed) else []
    starts = [PAPER_START] + [(angles[i], stiffness[j]) for i, j in picks]
    return list(dict.fromkeys(starts))  # without repeats, in order


def trajectory_part(
    config: Config,
    runner: LaneRunner,
    genome: list[float],
    best_map: StabilityMapResult,
    folder: Path,
) -> TrajectoryPart:
    """α–k paths of the best online rule set from :func:`trajectory_starts` (flat ground)."""
    starts = tuple(trajectory_starts(best_map))
    online = {"mode": sim.Mode.ONLINE, "genome": genome, "starts": starts}
    kind, name = AnalysisKind.TRAJECTORY, "trajectory_online.png"
    return figure(TrajectoryPart, config, runner, folder, name, kind, **online)


def step_part(
    config: Config, runner: LaneRunner, genomes: dict[str, list[float]], folder: Path
) -> StepPart:
    """Offline and online best from :data:`PAPER_START` facing a step of :data:`PAPER_STEP` m
    at t_max / 2; one figure per mode and both stacked (step_2_5_offline_vs_online)."""
    parts: dict[str, TrajectoryPart] = {}
    for mode in MODES:
        parts[str(mode)] = figure(
            TrajectoryPart, config, runner, folder, f"step_2_5_{mode}.png",
            AnalysisKind.TRAJECTORY, mode=mode, genome=genomes[str(mode)],
            scenario=config.scenario(PAPER_STEP), starts=(PAPER_START,),
        )  # fmt: skip
    stacked = _stack(folder, "step_2_5_offline_vs_online.png", [p.figure for p in parts.values()])
    return StepPart(**parts, figure=stacked)


def sweep_part(config: Config, runner: LaneRunner, genome: list[float], folder: Path) -> SweepPart:
    """Success rate and mean recovery per step height, the best online rule set vs none."""
    online = {"mode": sim.Mode.ONLINE, "genome": genome, "step_heights": config.step_heights}
    kind, name = AnalysisKind.STEP_SWEEP, "step_sweep_online.png"
    return figure(SweepPart, config, runner, folder, name, kind, **online)


def run_experiments(
    config: Config, workers: Workers, folder: Path, timings: Timings, log: Log
) -> dict[str, Any]:
    """Every part of the module's table, timed; the parts by name (the fields of
    :class:`~clients.reproduce.results.Reproduction` from ``baseline`` to ``sweep``)."""
    out: dict[str, Any] = {}
    with runner_for(workers) as runner:
        with timings.part("baseline"):
            out["baseline"] = baseline_part(config, runner, folder)
        log(f"baseline: {out['baseline'].success_rate:.2f}% of starts")
        with timings.part("evolution"):
            out["runs"] = evolution_part(config, workers, folder, log)
        best = {str(m): best_of(out["runs"], m).best.genome for m in MODES}
        online = best[str(sim.Mode.ONLINE)]
        with timings.part("maps"):
            maps = {str(m): map_part(config, runner, best[str(m)], m, folder) for m in MODES}
            out["maps"] = Maps(**maps)
        log("maps done")
        with timings.part("ablation"):
            out["ablation"] = ablation_part(config, runner, online, folder)
        with timings.part("trajectories"):
            online_map = out["maps"].online
            out["trajectory"] = trajectory_part(config, runner, online, online_map, folder)
        with timings.part("step"):
            out["step"] = step_part(config, runner, best, folder)
        with timings.part("step sweep"):
            out["sweep"] = sweep_part(config, runner, online, folder)
        log("analyses done")
    return out
