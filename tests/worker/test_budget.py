"""The work budget against figures worked out by hand from SPEC's numbers."""

from __future__ import annotations

import math

import pytest

import sim
from worker.analyses import AnalysisKind, AnalysisSpec
from worker.analyses.trajectory import TRACE_RUNS
from worker.budget import BYTES_PER_LANE, analysis_budget, evolution_budget
from worker.settings import EvolutionSettings

GENOME = (0, 1, 0, 0.93, 0.4, 0, 1, 1, 0.04, 0.72)
SMALL = sim.Grid(sim.Axis(60, 80, 4), sim.Axis(10_000, 40_000, 5))  # 20 starts


def test_paper_scale_evolutions() -> None:
    """SPEC §5: 50 genomes × 1,600 starts × 100 generations, t_max 100 s at dt 1 ms; the final
    map adds 2 × 1,600 lanes; offline runs up to 100 episodes of 100,000 steps."""
    for mode, steps in (("online", 100_000), ("offline", 100 * 100_000)):
        budget = evolution_budget(EvolutionSettings(mode=mode))
        assert budget.lanes == 50 * 1600 * 100 + 2 * 1600
        assert budget.steps_per_lane == steps
        assert budget.lane_steps == (50 * 1600 * 100 + 3200) * steps
        assert budget.lanes_per_call == min(80_000, sim.LANES_PER_CALL)  # a generation, at most
        assert budget.bytes_per_call == budget.lanes_per_call * BYTES_PER_LANE


def test_steps_round_up_and_follow_the_scenario() -> None:
    settings = EvolutionSettings(
        generations=3, population=6, grid=SMALL, scenario=sim.Scenario(t_max=1.0, dt=0.003)
    )
    budget = evolution_budget(settings)
    assert budget.steps_per_lane == 334  # 333.3 steps of 3 ms: the last one is taken too
    assert budget.lanes == 3 * 6 * 20 + 2 * 20
    offline = evolution_budget(EvolutionSettings(mode="offline", rules=sim.Rules(max_episodes=7)))
    assert offline.steps_per_lane == 7 * 100_000


def test_a_terrain_set_counts_every_terrain_of_every_generation() -> None:
    """4 terrains: each genome runs 4 × 20 lanes a generation; the final map stays on one."""
    scenario = sim.Scenario(t_max=1.0, dt=0.003, step_heights=(0, -0.5, -1, -2.5))
    budget = evolution_budget(
        EvolutionSettings(generations=3, population=6, grid=SMALL, scenario=scenario)
    )
    assert budget.lanes == 3 * 6 * 4 * 20 + 2 * 20
    assert budget.lanes_per_call == 6 * 4 * 20


def test_a_large_generation_is_held_in_bounded_calls() -> None:
    huge = sim.Grid(sim.Axis(20, 90, 200), sim.Axis(2000, 80_000, 200))
    budget = evolution_budget(EvolutionSettings(population=500, grid=huge, generations=1))
    assert budget.lanes == 500 * 40_000 + 2 * 40_000
    assert budget.lanes_per_call == sim.LANES_PER_CALL < 500 * 40_000


def test_analyses_count_their_batches() -> None:
    def spec(**options: object) -> AnalysisSpec:
        return AnalysisSpec(grid=SMALL, scenario=sim.Scenario(t_max=2.0), **options)  # type: ignore[arg-type]

    steps = 2000  # 2 s at 1 ms
    cases = [
        (spec(kind=AnalysisKind.STABILITY_MAP, genome=GENOME), 2 * 20),  # with the baseline
        (spec(kind=AnalysisKind.STABILITY_MAP), 20),  # the non-adapting model alone
        (spec(kind=AnalysisKind.STEP_SWEEP, genome=GENOME, step_heights=(-1, 0, 0.2)), 6 * 20),
        (spec(kind=AnalysisKind.ABLATION, genome=GENOME), 4 * 20),
        (spec(kind=AnalysisKind.TRAJECTORY, genome=GENOME, starts=((70, 2e4), (60, 3e4))), 24),
    ]
    for analysis, lanes in cases:
        budget = analysis_budget(analysis)
        assert (budget.lanes, budget.steps_per_lane) == (lanes, steps), analysis.kind
        assert budget.lanes_per_call == 20  # one batch: the grid
        assert budget.lane_steps == lanes * steps
    offline = analysis_budget(
        AnalysisSpec(kind=AnalysisKind.ABLATION, mode="offline", genome=GENOME)
    )
    assert offline.lane_steps == 4 * 1600 * 100 * 100_000


def _stance_steps(run: sim.Trajectory, dt: float) -> int:
    """The RK4 steps a traced run took: per stance (touchdown to liftoff, fall or t_max), the
    full steps up to the one that crossed its end, and the partial step to the end itself."""
    steps, touchdown = 0, None
    for event in run.events:
        if event.kind == "touchdown":
            touchdown = event.t
        elif touchdown is not None and event.kind in ("liftoff", "fall", "survive"):
            steps += max(1, math.ceil((event.t - touchdown) / dt - 1e-9)) + 1
            touchdown = None
    return steps


@pytest.mark.parametrize("mode", ["online", "offline"])
@pytest.mark.parametrize("dt", [1e-3, 1e-2])
def test_the_steps_of_real_runs_are_within_the_bound(mode: str, dt: float) -> None:
    """Traced runs (each step of each stance counted, the shortcut off) from starts across the
    grid, the rule set of SPEC's fixture and the non-adapting model, slow and fast starts: none
    takes more RK4 steps than ``sim.Problem.max_steps_per_lane``, and the long ones take some."""
    most = 0.0
    for speed in (1.0, 5.0, 12.0):
        body = sim.Body(start_speed=speed)
        scenario = sim.Scenario(t_max=20.0, dt=dt)
        bound = sim.Problem(mode=sim.Mode(mode), body=body, scenario=scenario).max_steps_per_lane
        for genome in (GENOME, None):
            for start in ((30, 5000), (60, 20_000), (70, 20_000), (85, 60_000)):
                run = sim.trace(genome, start, mode, scenario=scenario, body=body)
                steps = _stance_steps(run, dt)
                assert steps <= bound, (speed, genome, start, steps, bound)
                most = max(most, steps / bound)
    assert 0.05 < most < 1  # the count is real: some runs step for a good part of t_max


def test_a_trajectory_counts_a_second_run_of_each_start() -> None:
    """sim.trace runs a lane again, with room for every event, when it had more than it
    guessed: the budget counts both runs."""
    spec = AnalysisSpec(
        kind=AnalysisKind.TRAJECTORY, genome=GENOME, grid=SMALL, starts=((70, 2e4),) * 3
    )
    assert analysis_budget(spec).lanes == 20 + TRACE_RUNS * 3 == 26
