"""Checked runs (how a job stops within seconds): the lanes of a batch run in short kernel
calls with the check between them, and the results are bit-identical to an unsplit run's —
for every analysis kind and for the GA's evaluator, whose later batches start at the pace its
earlier ones reached. A check that raises stops the run there."""

from __future__ import annotations

import numpy as np
import pytest

import sim
from worker.analyses import AnalysisKind, AnalysisSpec, run_analysis
from worker.evaluators import LocalEvaluator
from worker.operators import random_genomes
from worker.runners import LocalRunner, batch_lanes

GRID = sim.Grid(angles=sim.Axis(40.0, 80.0, 4), stiffness=sim.Axis(5_000.0, 60_000.0, 4))
SCENARIO = sim.Scenario(t_max=6.0)
RULE = (1, 0, 0, 0.5, 0.3, 1, 1, 0, 0.2, 0.6)
SPECS = {
    AnalysisKind.STABILITY_MAP: {},
    AnalysisKind.STEP_SWEEP: {"step_heights": (-0.02, 0.0, 0.03)},
    AnalysisKind.ABLATION: {},
    AnalysisKind.TRAJECTORY: {"starts": ((60.0, 20_000.0), (70.0, 30_000.0))},
}


class Counter:
    """A check that counts its calls and raises on call ``fail_at`` (never when None)."""

    def __init__(self, fail_at: int | None = None) -> None:
        self.calls, self.fail_at = 0, fail_at

    def __call__(self) -> None:
        self.calls += 1
        if self.calls == self.fail_at:
            raise InterruptedError(f"stopped at call {self.calls}")


@pytest.mark.parametrize("mode", ["online", "offline"])
@pytest.mark.parametrize("kind", list(SPECS))
def test_a_checked_analysis_is_bit_identical(kind: AnalysisKind, mode: str) -> None:
    spec = AnalysisSpec(
        kind=kind, mode=sim.Mode(mode), genome=RULE, grid=GRID, scenario=SCENARIO, **SPECS[kind]
    )
    check = Counter()
    split = run_analysis(spec, LocalRunner(check, call_seconds=0))  # one lane a call
    whole = run_analysis(spec, LocalRunner())
    assert split.model_dump(mode="json") == whole.model_dump(mode="json")
    maps = {"stability_map": 2, "step_sweep": 6, "ablation": 4, "trajectory": 1}[kind]
    assert check.calls >= maps * GRID.size + len(spec.starts)


def test_a_checked_evaluator_gives_the_same_fitness() -> None:
    """Offline, t_max 100 s: the first call holds a few lanes, the next ones more."""
    problem = sim.make_problem("offline", scenario=sim.Scenario(t_max=100.0))
    genomes = random_genomes(np.random.default_rng(5), 6)
    check = Counter()
    split = LocalEvaluator(problem, GRID, check).evaluate(genomes)
    whole = LocalEvaluator(problem, GRID).evaluate(genomes)
    assert 1 < check.calls < batch_lanes(6, problem, GRID)
    for name in ("success_rate", "mean_recovery", "terrain_success_rate"):
        assert np.array_equal(getattr(split, name), getattr(whole, name)), name


def test_a_checked_evaluators_next_batches_start_at_its_pace() -> None:
    """The first batch ramps up from a few lanes a call; the next ones (the GA's next
    generations) start at the pace it reached, in far fewer calls, with the same fitness."""
    problem = sim.make_problem("offline", scenario=sim.Scenario(t_max=100.0))
    genomes = random_genomes(np.random.default_rng(5), 6)
    check = Counter()
    evaluator = LocalEvaluator(problem, GRID, check)
    first = evaluator.evaluate(genomes)
    ramp = check.calls
    again = [evaluator.evaluate(genomes[::-1]) for _ in range(2)]
    assert ramp > 2 and check.calls - ramp <= 2 * 2, (ramp, check.calls)
    whole = LocalEvaluator(problem, GRID).evaluate(genomes[::-1])
    for fitness in again:
        assert np.array_equal(fitness.success_rate, whole.success_rate)
        assert np.array_equal(fitness.mean_recovery, whole.mean_recovery)
    assert np.array_equal(first.success_rate, whole.success_rate[::-1])


def test_a_check_that_raises_stops_the_run() -> None:
    spec = AnalysisSpec(kind=AnalysisKind.ABLATION, genome=RULE, grid=GRID, scenario=SCENARIO)
    check = Counter(fail_at=3)
    with pytest.raises(InterruptedError, match="stopped at call 3"):
        run_analysis(spec, LocalRunner(check, call_seconds=0))
    assert check.calls == 3
