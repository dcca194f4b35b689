"""The work budget of an evolution or an analysis: an upper bound of its cost, from its settings.

A *lane* is one run of one rule set from one start of the grid on one terrain (offline: up to
``max_episodes`` episodes, each restarting from the start state). A *lane-step* is one RK4 step
of ``dt`` seconds of one lane: flights are solved exactly, so a run of ``t_max`` seconds takes
at most ``ceil(t_max / dt)`` of them. The budget of a job is

- ``lanes``: every lane it runs — population × terrains × grid starts per generation, times the
  generations, plus the final stability map of an evolution (the best rule set and the
  non-adapting model); an analysis's batches (see :func:`analysis_budget`);
- ``steps_per_lane``: ``sim.Problem.max_steps_per_lane``, ``ceil(t_max / dt)``, times
  ``max_episodes`` offline;
- ``lane_steps`` = lanes × steps_per_lane, the figure the service's limit applies to. Real runs
  cost far less (most lanes fall early, periodic gaits are skipped), but never more: a stance
  takes one step per dt of it and a partial last one, and the flights, which take none, are far
  longer than a step (tests/worker/test_budget.py counts the steps of traced runs: at most a
  third of the bound);
- ``lanes_per_call``: the most lanes one kernel call holds at once — a generation's (or a
  batch's) lanes, at most ``sim.LANES_PER_CALL``; ``bytes_per_call`` = lanes_per_call ×
  :data:`BYTES_PER_LANE`.

SPEC's paper-scale evolution (50 genomes × 1,600 starts × 100 generations, t_max 100 s, dt 1 ms)
is 8.0 × 10⁶ lanes (+ 3,200 for the final map) of 10⁵ steps online and 10⁷ offline (100
episodes): 8.0 × 10¹¹ and 8.0 × 10¹³ lane-steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import sim
from worker.analyses import ANALYSES, AnalysisSpec
from worker.analyses.stability_map import map_batches
from worker.settings import EvolutionSettings

#: Peak memory of one lane in a kernel call and its outcome, bytes: an upper bound (measured:
#: 129 B per lane for 65,536 lanes of ``sim.evaluate``, tracemalloc; the runners' chunked
#: outcomes and their interleaving add a few copies of the 56 B outcome row).
BYTES_PER_LANE = 1024


@dataclass(frozen=True)
class Budget:
    """The upper bound of a job's work (see the module docstring for each figure)."""

    lanes: int
    steps_per_lane: int
    lanes_per_call: int

    @property
    def lane_steps(self) -> int:
        """Lanes × RK4 steps per lane: the most lane-steps the job may integrate."""
        return self.lanes * self.steps_per_lane

    @property
    def bytes_per_call(self) -> int:
        """Estimated peak memory of one kernel call, bytes."""
        return self.lanes_per_call * BYTES_PER_LANE


def _budget(batches: list[int], problem: sim.Problem) -> Budget:
    """The budget of lanes run as ``batches`` (lanes per kernel batch), all of ``problem``'s
    scenario and mode."""
    return Budget(
        lanes=sum(batches),
        steps_per_lane=problem.max_steps_per_lane,
        lanes_per_call=min(max(batches), sim.LANES_PER_CALL),
    )


def evolution_budget(settings: EvolutionSettings) -> Budget:
    """An evolution: every generation's population over its terrains × the grid, then the
    final map (on one terrain)."""
    generation = sim.lane_count(settings.population, settings.grid, settings.scenario.terrains)
    batches = [generation] * settings.generations + map_batches(settings.grid, True)
    return _budget(batches, settings.problem())


def analysis_budget(spec: AnalysisSpec) -> Budget:
    """An analysis: its batches over the grid (its kind's ``batches`` in
    :data:`worker.analyses.ANALYSES`) — a map (with the non-adapting one), two maps per step
    height, four ablation variants, or the non-adapting map and
    :data:`worker.analyses.TRACE_RUNS` lanes per trajectory start."""
    return _budget(ANALYSES[spec.kind].batches(spec), spec.problem())
