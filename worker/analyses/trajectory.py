"""``trajectory`` (paper Fig. 9, 13, 14, 17): α and k after every apex and the body path for
chosen starts (option ``starts``; offline: all episodes, one after the other), drawn over the
non-adapting model's flat-ground map.

Trajectories are single lanes and run in-process with :func:`sim.trace`, the runner's check
(:meth:`worker.runners.LaneRunner.check`: a job's cancellation) between them."""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Literal

from pydantic import Field

import sim
from worker.analyses.spec import (
    Analysis,
    AnalysisResultBase,
    AnalysisSpec,
    baseline,
    common_fields,
    evaluate,
)
from worker.results import BoolMap, Result

if TYPE_CHECKING:
    import numpy as np

    from worker.runners import LaneRunner

MAX_APEX_POINTS = 5_000  # per run: longer apex series are thinned evenly (ends kept)
MAX_PATH_POINTS = 2_000  # per run: the same for the body path
#: The most runs a trajectory start costs: :func:`sim.trace` runs its lane again, with room
#: for every event, when the first run had more events than it guessed.
TRACE_RUNS = 2


class TrajectoryRun(Result):
    """One traced start: the apex series, the body path (both thinned evenly when long) and the
    run's figures."""

    start: tuple[float, float] = Field(description="[angle deg, stiffness N/m]")
    apex_t: list[float] = Field(description="s, per apex")
    alpha: list[float] = Field(description="deg, in force after each apex's update")
    k: list[float] = Field(description="N/m, in force after each apex's update")
    episode: list[int] = Field(description="the episode of each apex (1 online)")
    path_t: list[float] = Field(description="s, per body path point")
    path_x: list[float] = Field(description="m")
    path_y: list[float] = Field(description="m")
    path_episode: list[int]
    thinned: bool = Field(description="whether the series were thinned")
    success: bool
    recovery: float
    final_alpha: float = Field(description="deg")
    final_k: float = Field(description="N/m")
    distance: float = Field(description="m")


class TrajectoryResult(AnalysisResultBase):
    """Traced starts over the non-adapting model's flat-ground map."""

    kind: Literal["trajectory"]
    runs: list[TrajectoryRun]
    baseline_success: BoolMap = Field(description="the non-adapting model's success (flat)")


def run(spec: AnalysisSpec, runner: LaneRunner) -> TrajectoryResult:
    """Per start, the traced run; the non-adapting model's success on ``grid`` on flat ground
    (the J curve the paths are drawn over)."""
    flat = replace(spec.scenario, step_height=0.0)
    (base,) = evaluate(runner, spec.grid, [baseline(spec, flat)])
    genome = None if spec.genome is None else spec.genes[0]
    runs = []
    for start in spec.starts:  # one lane each: the runner's check between them
        runner.check()
        runs.append(_trace(genome, start, spec))
    return TrajectoryResult(
        **common_fields(spec), runs=runs, baseline_success=base.success[0].tolist()
    )


def _trace(
    genome: np.ndarray | None, start: tuple[float, float], spec: AnalysisSpec
) -> TrajectoryRun:
    run = sim.trace(
        genome,
        start,
        spec.mode,
        scenario=spec.scenario,
        adapt=spec.adapt,
        body=spec.body,
        rules=spec.rules,
    )
    apex = _thin(len(run.apex_t), MAX_APEX_POINTS)
    path = _thin(len(run.path_t), MAX_PATH_POINTS)
    return TrajectoryRun(
        start=start,
        apex_t=run.apex_t[apex].tolist(),
        alpha=run.alpha[apex].tolist(),
        k=run.k[apex].tolist(),
        episode=run.episode[apex].tolist(),
        path_t=run.path_t[path].tolist(),
        path_x=run.path_x[path].tolist(),
        path_y=run.path_y[path].tolist(),
        path_episode=run.path_episode[path].tolist(),
        thinned=bool(len(apex) < len(run.apex_t) or len(path) < len(run.path_t)),
        success=run.success,
        recovery=run.recovery,
        final_alpha=run.final_alpha,
        final_k=run.final_k,
        distance=run.distance,
    )


def _thin(n: int, most: int) -> np.ndarray:
    """Indices of at most ``most`` of n points, evenly spread, both ends kept."""
    import numpy as np

    if n <= most:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, most).round().astype(int))


def batches(spec: AnalysisSpec) -> list[int]:
    """Lanes per runner batch of :func:`run`: the non-adapting map, then :data:`TRACE_RUNS`
    single lanes per start."""
    return [spec.grid.size] + [1] * (TRACE_RUNS * len(spec.starts))


ANALYSIS = Analysis(
    result=TrajectoryResult,
    run=run,
    batches=batches,
)
