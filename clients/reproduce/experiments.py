"""The experiments of the reproduction of Walker & Hauser 2019 on slipevo (``slipevo reproduce``).

:class:`Config` is one reproduction's settings; the functions below are the analyses of the
rule sets the GA runs found (:mod:`clients.reproduce.protocol` runs them in this order):

| part         | paper               | what runs                                                  |
|--------------|---------------------|------------------------------------------------------------|
| evolution    | Table 1, Fig. 10    | the GA per mode × criterion × seed (:mod:`~.evolution`)    |
| baseline     | Fig. 2              | the non-adapting stability map (offline units: episodes)   |
| maps         | Table 1, Fig. 10    | each mode's top three rule sets over the grid              |
| ablation     | Fig. 12             | the best online rule set with α only, k only, neither      |
| trajectories | Fig. 9, 13          | α–k of the best online rule set from a few starts          |
| step         | Fig. 14             | offline vs online best from (69°, 26 kN/m), step −2.5 m    |
| step sweep   | Fig. 15, 16         | the top three online rule sets vs non-adapting per height  |
| robustness   | Fig. 16 (SPEC §7)   | online rules evolved on flat ground vs on a terrain set    |

Every step is at half of ``t_max``. Each analysis is an :class:`~worker.analyses.AnalysisSpec`
handed to the executor's ``analyse`` (:mod:`clients.reproduce.executors`), which runs it here,
on Ray or on a job service.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, fields
from typing import Any, TypeVar

import numpy as np
from pydantic import BaseModel

import sim
from clients.reproduce.executors import Analyse
from clients.reproduce.output import Output
from clients.reproduce.results import (
    AblationPart,
    BaselinePart,
    GARun,
    MapPart,
    Maps,
    PaperGrid,
    StepPart,
    SweepPart,
    Sweeps,
    TrajectoryPart,
)
from clients.reproduce.runs import RunSpec, run_name
from worker import plots
from worker.analyses import AnalysisKind, AnalysisResult, AnalysisSpec
from worker.analyses.stability_map import StabilityMapResult
from worker.fitness import Aggregate, Criterion
from worker.settings import EvolutionSettings, from_json_dict

MODES = (sim.Mode.OFFLINE, sim.Mode.ONLINE)
CRITERIA = (Criterion.SUCCESS_RATE, Criterion.RECOVERY_TIME)
PAPER_START = (69.0, 26_000.0)  # deg, N/m: the start of the paper's Fig. 14
PAPER_STEP = -2.5  # m: the step of Fig. 14
STEP_HEIGHTS = (-2.5, -2.0, -1.5, -1.0, -0.5, -0.25, 0.0, 0.1, 0.2, 0.3)  # m
TERRAIN = (0.0, -0.5, -1.0, -2.5)  # m: the robustness experiment's terrain set
Part = TypeVar("Part", bound=BaseModel)


@dataclass(frozen=True)
class Config:
    """One reproduction's settings.

    setting: a name for the report (quick, full, …); grid: the start grid of every map and GA
    run; t_max: s, every run's time limit (steps are at t_max / 2); population, generations and
    seeds: of each GA run (one run per mode × criterion × seed); step_heights: m, of the step
    sweep; paper_baseline: also evaluate the non-adapting model on SPEC's 40 × 40 grid at 100 s
    (cheap) when ``grid`` or ``t_max`` differ from it; terrain: m, the step heights of the
    robustness experiment's terrain-set runs (online, success_rate, each seed; None: no
    robustness experiment), whose fitness is the ``aggregate`` (mean or min) over them.
    """

    setting: str
    grid: sim.Grid = field(default_factory=sim.Grid)
    t_max: float = 100.0
    population: int = 50
    generations: int = 100
    seeds: tuple[int, ...] = (1, 2, 3)
    step_heights: tuple[float, ...] = STEP_HEIGHTS
    paper_baseline: bool = True
    terrain: tuple[float, ...] | None = TERRAIN
    aggregate: Aggregate = Aggregate.MEAN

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

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Config:
        """The inverse of :meth:`to_dict` (``ValueError`` for a bad or unknown field)."""
        if unknown := sorted(set(data) - {f.name for f in fields(cls)}):
            raise ValueError(f"unknown fields: {', '.join(unknown)}")
        return from_json_dict(cls, data)


def quick_config(seeds: int = 1) -> Config:
    """Reduced settings (about 1–2 min on 2 cores): 16 × 16 grid over SPEC's ranges, t_max
    40 s, population 20, 12 generations, seeds 1 … ``seeds``, and the robustness experiment on
    :data:`TERRAIN`."""
    grid = sim.Grid(angles=sim.Axis(20.0, 90.0, 16), stiffness=sim.Axis(2_000.0, 80_000.0, 16))
    return Config(
        "quick", grid=grid, t_max=40.0, population=20, generations=12, seeds=_seeds(seeds)
    )


def full_config(seeds: int = 3) -> Config:
    """The paper's scale: 40 × 40 grid, t_max 100 s, population 50, 100 generations, seeds
    1 … ``seeds`` (the paper ran 3 per mode and criterion), and the robustness experiment on
    :data:`TERRAIN`."""
    return Config("full", seeds=_seeds(seeds))


def _seeds(count: int) -> tuple[int, ...]:
    if count < 1:
        raise ValueError(f"seeds must be >= 1, got {count}")
    return tuple(range(1, count + 1))


# --- timing --------------------------------------------------------------------------------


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


def analysis(analyse: Analyse, kind: AnalysisKind, **fields: Any) -> AnalysisResult:
    """Run one :class:`AnalysisSpec` of ``kind`` with ``fields``; its result."""
    return analyse(AnalysisSpec(kind=kind, **fields))


def figure(
    part: type[Part],
    config: Config,
    analyse: Analyse,
    out: Output,
    name: str,
    kind: AnalysisKind,
    **fields: Any,
) -> Part:
    """:func:`analysis` on the config's grid and flat scenario (unless ``fields`` say
    otherwise), with its figure saved as ``name``: the ``part`` (the result and ``figure``)."""
    fields = {"grid": config.grid, "scenario": config.scenario(), **fields}
    if fields.get("genome") is not None:
        fields["genome"] = tuple(fields["genome"])
    result = analysis(analyse, kind, **fields)
    path = out.save(name, plots.analysis_plot(result))
    return part.model_validate({**dict(result), "figure": path})


def baseline_part(config: Config, analyse: Analyse, out: Output) -> BaselinePart:
    """The non-adapting map on the config's grid, in offline units (recovery in episodes, as the
    paper's 97), and its figures on SPEC's grid at 100 s (``paper_grid``) when asked."""
    kind = AnalysisKind("stability_map")
    result = figure(
        BaselinePart, config, analyse, out, "baseline_map.png", kind, mode=sim.Mode.OFFLINE
    )
    if config.paper_baseline and not config.is_paper_scale:
        paper = analysis(analyse, AnalysisKind("stability_map"), mode=sim.Mode.OFFLINE)
        assert isinstance(paper, StabilityMapResult)
        grid = PaperGrid(
            success_rate=paper.success_rate, mean_recovery=paper.mean_recovery, grid=paper.grid
        )
        result = result.model_copy(update={"paper_grid": grid})
    return result


def run_specs(config: Config) -> list[RunSpec]:
    """The protocol's GA runs on flat ground: mode × criterion × seed, in that order."""
    return [
        RunSpec(
            run_name(mode, criterion, seed, rough=False), config.settings(mode, criterion, seed)
        )
        for mode in MODES
        for criterion in CRITERIA
        for seed in config.seeds
    ]


def maps_part(config: Config, analyse: Analyse, top: dict[str, list[GARun]], out: Output) -> Maps:
    """The stability map (with the non-adapting region) of each mode's top rule sets, figures
    map_MODE_topN."""
    kind, maps = AnalysisKind("stability_map"), {}
    for mode, runs in top.items():
        maps[mode] = [
            figure(MapPart, config, analyse, out, f"map_{mode}_top{rank}.png", kind,
                   mode=mode, genome=run.best.genome)
            for rank, run in enumerate(runs, start=1)
        ]  # fmt: skip
    return Maps(**maps)


def ablation_part(
    config: Config, analyse: Analyse, genome: list[float], out: Output
) -> AblationPart:
    """The best online rule set with both halves, α only, k only and neither."""
    online = {"mode": sim.Mode.ONLINE, "genome": genome}
    kind = AnalysisKind("ablation")
    return figure(AblationPart, config, analyse, out, "ablation_online.png", kind, **online)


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
    analyse: Analyse,
    genome: list[float],
    best_map: StabilityMapResult,
    out: Output,
) -> TrajectoryPart:
    """α–k paths of the best online rule set from :func:`trajectory_starts` (flat ground)."""
    starts = tuple(trajectory_starts(best_map))
    online = {"mode": sim.Mode.ONLINE, "genome": genome, "starts": starts}
    kind, name = AnalysisKind("trajectory"), "trajectory_online.png"
    return figure(TrajectoryPart, config, analyse, out, name, kind, **online)


def step_part(
    config: Config, analyse: Analyse, genomes: dict[str, list[float]], out: Output
) -> StepPart:
    """Offline and online best from :data:`PAPER_START` facing a step of :data:`PAPER_STEP` m
    at t_max / 2; one figure per mode and both stacked (step_2_5_offline_vs_online)."""
    parts: dict[str, TrajectoryPart] = {}
    for mode in MODES:
        parts[str(mode)] = figure(
            TrajectoryPart, config, analyse, out, f"step_2_5_{mode}.png",
            AnalysisKind("trajectory"), mode=mode, genome=genomes[str(mode)],
            scenario=config.scenario(PAPER_STEP), starts=(PAPER_START,),
        )  # fmt: skip
    stacked = out.stack("step_2_5_offline_vs_online.png", [p.figure for p in parts.values()])
    return StepPart(**parts, figure=stacked)


def sweep_part(
    config: Config, analyse: Analyse, genome: list[float], out: Output, name: str
) -> SweepPart:
    """Success rate and mean recovery per step height, an online rule set vs none."""
    online = {"mode": sim.Mode.ONLINE, "genome": genome, "step_heights": config.step_heights}
    return figure(SweepPart, config, analyse, out, name, AnalysisKind("step_sweep"), **online)


def sweeps_part(config: Config, analyse: Analyse, top: list[GARun], out: Output) -> Sweeps:
    """The step sweep of each top online rule set and all of them on one figure."""
    parts = [
        sweep_part(config, analyse, run.best.genome, out, f"step_sweep_online_top{rank}.png")
        for rank, run in enumerate(top, start=1)
    ]
    labelled = [(f"online #{rank}", part) for rank, part in enumerate(parts, start=1)]
    title = "Step sweep — the top online rule sets vs non-adapting"
    path = out.save("step_sweep_online.png", plots.step_sweeps_plot(labelled, title))
    return Sweeps(rule_sets=parts, figure=path)
