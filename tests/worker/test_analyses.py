"""The four analyses on a small grid, against independent expectations: the reference model of
tests/sim (``oracle``, lane by lane from docs/MODEL.md, not the kernel), ``sim.evaluate`` and the
GA's fitness with the corresponding settings, and physical facts of the ablated rules."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import oracle
import pytest

import sim
from worker.analyses import AnalysisKind, AnalysisSpec, analysis_result, run_analysis
from worker.evaluators import LocalEvaluator
from worker.runners import LocalRunner

GRID = sim.Grid(angles=sim.Axis(60.0, 80.0, 5), stiffness=sim.Axis(10_000.0, 40_000.0, 5))
SCENARIO = sim.Scenario(t_max=8.0)
#: The paper-scale online run's best rule set (BENCHMARKS.md).
ONLINE_BEST = (0, 1, 0, 0.927211, 0.3963, 0, 1, 1, 0.0400397, 0.718711)
#: A rule set whose offline learning moves both parameters.
OFFLINE_RULE = (1, 0, 0, 0.5, 0.3, 1, 1, 0, 0.2, 0.6)


def analyse(kind: str, mode: str = "online", genome: object = ONLINE_BEST, **options: object):
    spec = AnalysisSpec(
        kind=AnalysisKind(kind),
        mode=sim.Mode(mode),
        genome=None if genome is None else tuple(genome),  # type: ignore[arg-type]
        grid=GRID,
        scenario=options.pop("scenario", SCENARIO),  # type: ignore[arg-type]
        **options,  # type: ignore[arg-type]
    )
    typed = run_analysis(spec, LocalRunner())
    assert typed.kind == kind
    result = typed.model_dump(mode="json")  # the JSON the service stores
    assert json.loads(json.dumps(result)) == result and analysis_result(result) == typed
    return result


def assert_like(figures: dict, expected: oracle.Expected) -> None:
    """A map's success per start exactly, its recovery to 1e-6, as the reference has them."""
    assert np.array_equal(figures["success"], expected.success)
    assert np.allclose(figures["recovery"], expected.recovery, rtol=0, atol=1e-6)
    assert figures["success_rate"] == expected.success_rate
    assert figures["mean_recovery"] == pytest.approx(expected.mean_recovery, abs=1e-6)


@pytest.mark.parametrize("mode", ["online", "offline"])
def test_the_non_adapting_map_is_the_baseline_evaluation(mode: str) -> None:
    result = analyse("stability_map", mode, genome=None)
    baseline = oracle.expected(None, mode, GRID, SCENARIO)
    assert result["genome"] is None and result["rendering"].startswith("non-adapting")
    assert_like(result, baseline)
    assert 0 < result["success_rate"] < 100
    assert result["baseline_success"] == result["success"]
    # starts that never adapt keep their start parameters
    alpha0, k0 = GRID.starts()
    assert np.allclose(result["final_alpha"], alpha0.reshape(5, 5))
    assert np.allclose(result["final_k"], k0.reshape(5, 5))


def test_the_non_adapting_map_on_specs_grid_has_specs_figures() -> None:
    """SPEC §4: the non-adapting model succeeds from 45 of the 1,600 default starts, mean
    recovery 97.1875 (s online; the same number of episodes offline)."""
    spec = AnalysisSpec(kind=AnalysisKind.STABILITY_MAP, mode=sim.Mode.ONLINE)
    result = run_analysis(spec, LocalRunner()).model_dump(mode="json")
    assert np.sum(result["success"]) == 45 and result["success_rate"] == 100 * 45 / 1600
    assert result["mean_recovery"] == pytest.approx(97.1875)
    assert result["grid"]["angles"][0] == 20 and result["grid"]["angles"][-1] == 90
    assert result["grid"]["stiffness"][0] == 2_000 and result["grid"]["stiffness"][-1] == 80_000


@pytest.mark.parametrize(("mode", "genome"), [("online", ONLINE_BEST), ("offline", OFFLINE_RULE)])
def test_a_rule_sets_map_matches_its_fitness_and_the_baseline(mode: str, genome: tuple) -> None:
    result = analyse("stability_map", mode, genome=genome)
    fitness = LocalEvaluator(sim.make_problem(mode, scenario=SCENARIO), GRID).evaluate(
        np.array([genome], float)
    )
    assert result["success_rate"] == fitness.success_rate[0]
    assert result["mean_recovery"] == fitness.mean_recovery[0]
    assert 100 * np.mean(result["success"]) == result["success_rate"]
    assert_like(result, oracle.expected(genome, mode, GRID, SCENARIO))
    baseline = oracle.expected(None, mode, GRID, SCENARIO)
    assert np.array_equal(result["baseline_success"], baseline.success)
    assert result["baseline_success_rate"] == baseline.success_rate
    assert result["grid"]["angles"] == GRID.angles.values().tolist()
    cap = SCENARIO.t_max if mode == "online" else 100
    failed = ~np.array(result["success"])
    assert result["recovery_cap"] == cap and np.all(np.array(result["recovery"])[failed] == cap)


def test_ablation_both_halves_equal_the_rule_set_and_none_the_baseline() -> None:
    ablation = analyse("ablation")
    variants = {v["adapt"]: v for v in ablation["variants"]}
    assert list(variants) == ["both", "angle", "stiffness", "none"]
    own = analyse("stability_map")
    assert variants["both"]["success"] == own["success"]
    assert variants["both"]["success_rate"] == own["success_rate"]
    assert variants["both"]["mean_recovery"] == own["mean_recovery"]
    assert variants["none"]["success"] == own["baseline_success"]
    assert variants["none"]["success_rate"] == own["baseline_success_rate"]
    for adapt, variant in variants.items():
        assert_like(variant, oracle.expected(ONLINE_BEST, "online", GRID, SCENARIO, adapt=adapt))
    # the paper's finding for its top online rule: the angle half carries the success rate
    assert variants["angle"]["success_rate"] > variants["stiffness"]["success_rate"]


@pytest.mark.parametrize("adapt", ["angle", "stiffness"])
def test_an_ablated_half_leaves_the_other_parameter_at_its_start(adapt: str) -> None:
    evaluation = sim.evaluate(ONLINE_BEST, "online", grid=GRID, scenario=SCENARIO, adapt=adapt)
    alpha0, k0 = (x.reshape(5, 5) for x in GRID.starts())
    fixed, moved = (evaluation.k[0], evaluation.alpha[0]) if adapt == "angle" else (
        evaluation.alpha[0], evaluation.k[0])  # fmt: skip
    start_fixed, start_moved = (k0, alpha0) if adapt == "angle" else (alpha0, k0)
    assert np.array_equal(fixed, start_fixed)
    assert not np.array_equal(moved, start_moved)
    variant = {v["adapt"]: v for v in analyse("ablation")["variants"]}[adapt]
    assert variant["success_rate"] == evaluation.success_rate[0]


def test_a_step_sweep_equals_evaluations_with_each_step() -> None:
    heights = (-0.5, 0.0, 0.05)
    scenario = replace(SCENARIO, step_time=3.0)
    sweep = analyse("step_sweep", step_heights=heights, scenario=scenario)
    assert sweep["step_heights"] == list(heights) and sweep["step_time"] == 3.0
    for i, height in enumerate(heights):
        stepped = replace(scenario, step_height=height)
        rule = oracle.expected(ONLINE_BEST, "online", GRID, stepped)
        base = oracle.expected(None, "online", GRID, stepped)
        assert sweep["success_rate"][i] == rule.success_rate
        assert sweep["mean_recovery"][i] == pytest.approx(rule.mean_recovery, abs=1e-6)
        assert sweep["baseline_success_rate"][i] == base.success_rate
    flat = analyse("stability_map")
    assert sweep["success_rate"][1] == flat["success_rate"]  # height 0: flat ground


@pytest.mark.parametrize(("mode", "genome"), [("online", ONLINE_BEST), ("offline", OFFLINE_RULE)])
def test_a_trajectory_ends_at_the_evaluations_final_parameters(mode: str, genome: tuple) -> None:
    starts = ((65.0, 17_500.0), (75.0, 32_500.0))  # both on GRID: row 1/col 1, row 3/col 3
    result = analyse("trajectory", mode, genome=genome, starts=starts)
    expected = oracle.expected(genome, mode, GRID, SCENARIO)  # the reference, not the kernel
    assert np.array_equal(result["baseline_success"], oracle.expected(
        None, mode, GRID, SCENARIO).success)  # fmt: skip
    for run, (i, j) in zip(result["runs"], [(1, 1), (3, 3)], strict=True):
        # to the reference agreement's tolerances (tests/sim/test_reference_agreement.py)
        assert run["final_alpha"] == pytest.approx(expected.alpha[i, j], rel=1e-6)
        assert run["final_k"] == pytest.approx(expected.k[i, j], rel=1e-6)
        assert run["success"] == expected.success[i, j]
        assert run["recovery"] == pytest.approx(expected.recovery[i, j], abs=1e-6)
        lengths = {len(run[key]) for key in ("apex_t", "alpha", "k", "episode")}
        assert len(lengths) == 1 and lengths.pop() > 2
        assert len(run["path_x"]) == len(run["path_y"]) == len(run["path_episode"]) > 10
        assert np.all(np.diff(run["episode"]) >= 0) and run["episode"][0] == 1
        assert np.all(np.array(run["path_y"]) > -SCENARIO.t_max)  # a real, finite path
    if mode == "offline":  # offline: α and k only change between episodes
        run = result["runs"][0]
        for episode in set(run["episode"]):
            mask = np.array(run["episode"]) == episode
            assert len(set(np.array(run["alpha"])[mask])) == 1


def test_specs_round_trip_and_refuse_bad_options() -> None:
    spec = AnalysisSpec(kind="step_sweep", mode="offline", genome=OFFLINE_RULE, grid=GRID,
                        step_heights=(-1, 0))  # fmt: skip
    assert AnalysisSpec.from_dict(json.loads(json.dumps(spec.to_dict()))) == spec
    with pytest.raises(ValueError, match="step heights"):
        AnalysisSpec(kind="step_sweep", mode="online")
    with pytest.raises(ValueError, match="starts"):
        AnalysisSpec(kind="trajectory", mode="online")
    with pytest.raises(ValueError, match="option of trajectory"):
        AnalysisSpec(kind="stability_map", mode="online", starts=((70, 20_000),))
    with pytest.raises(ValueError, match="angle must be"):
        AnalysisSpec(kind="trajectory", mode="online", starts=((120, 20_000),))
    with pytest.raises(ValueError, match="gene 4"):
        AnalysisSpec(kind="ablation", mode="online", genome=(0, 1, 0, 2, 0.5, 0, 1, 1, 0.5, 0.5))
