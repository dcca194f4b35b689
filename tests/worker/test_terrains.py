"""Terrain sets: every genome over every terrain × start in one evaluation, the per-terrain
figures, their mean and min aggregation, and the records that carry them."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from small import SMALL_GRID, small_settings

import sim
from worker.evaluators import CachingEvaluator, LocalEvaluator
from worker.fitness import Aggregate, Criterion, Fitness
from worker.ga import evolve
from worker.run import best_record
from worker.runners import evaluate_chunk, interleave_outcomes
from worker.settings import EvolutionSettings
from worker.state import GAState, load_checkpoint, save_checkpoint

HEIGHTS = (0.0, -0.5, -1.0, 0.1)
#: A step at 2 s of a 5 s run, so that the terrains tell rule sets apart.
TERRAINS = sim.Scenario(t_max=5.0, step_time=2.0, step_heights=HEIGHTS)
RULES = sim.Rules(max_episodes=10)


def _settings(**overrides: object) -> EvolutionSettings:
    return small_settings(scenario=TERRAINS, population=6, generations=3, **overrides)


def _alone(genomes: np.ndarray, height: float, mode: str = "online") -> sim.Evaluation:
    """``sim.evaluate`` of the genomes on one terrain alone."""
    return sim.evaluate(
        genomes, mode, grid=SMALL_GRID, scenario=TERRAINS.on_terrain(height), rules=RULES
    )


def test_a_terrain_set_evaluates_each_terrain_as_sim_evaluate_does_alone(
    genomes: np.ndarray,
) -> None:
    ev = sim.evaluate(genomes, "online", grid=SMALL_GRID, scenario=TERRAINS, rules=RULES)
    assert ev.success.shape == (len(genomes), len(HEIGHTS), *SMALL_GRID.shape)
    assert ev.terrains == HEIGHTS
    for t, height in enumerate(HEIGHTS):
        alone = _alone(genomes, height)
        assert ev.success[:, t].tobytes() == alone.success.tobytes()
        assert ev.recovery[:, t].tobytes() == alone.recovery.tobytes()
        assert ev.terrain_success_rate[:, t].tobytes() == alone.success_rate.tobytes()
        assert ev.terrain_mean_recovery[:, t].tobytes() == alone.mean_recovery.tobytes()
    # the terrains differ, or the aggregation tests prove little
    assert len({ev.terrain_success_rate[:, t].tobytes() for t in range(len(HEIGHTS))}) >= 3


def test_one_terrain_keeps_the_shapes_and_figures_of_before(genomes: np.ndarray) -> None:
    ev = _alone(genomes, -0.5)
    assert ev.success.shape == (len(genomes), *SMALL_GRID.shape)
    assert ev.terrain_success_rate.shape == (len(genomes), 1)
    assert ev.terrain_success_rate[:, 0].tobytes() == ev.success_rate.tobytes()
    assert ev.terrain_mean_recovery[:, 0].tobytes() == ev.mean_recovery.tobytes()


def test_terrain_lanes_in_any_chunks_are_bit_identical(genomes: np.ndarray) -> None:
    problem = sim.make_problem("online", scenario=TERRAINS, rules=RULES)
    whole = evaluate_chunk(genomes, problem, SMALL_GRID, 0, 1)
    parts = interleave_outcomes(
        [evaluate_chunk(genomes, problem, SMALL_GRID, c, 7) for c in range(7)]
    )
    for name in ("success", "recovery", "alpha", "k", "distance"):
        assert getattr(parts, name).tobytes() == getattr(whole, name).tobytes()
    table = sim.lanes(genomes, SMALL_GRID, HEIGHTS)
    lane = (3 * len(HEIGHTS) + 2) * SMALL_GRID.size + 5  # genome 3, terrain 2, start 5
    assert table.genome_index[lane] == 3 and table.step_height[lane] == HEIGHTS[2]
    assert table.alpha0[lane] == SMALL_GRID.starts()[0][5]


def _hand(genomes: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[list[tuple[float, float]]]]:
    """Per genome: the mean over all its terrain × start lanes and its (success, recovery)
    per terrain, from each terrain evaluated alone."""
    alone = [_alone(genomes, h) for h in HEIGHTS]
    success = np.concatenate([a.success.reshape(len(genomes), -1) for a in alone], axis=1)
    recovery = np.concatenate([a.recovery.reshape(len(genomes), -1) for a in alone], axis=1)
    per = [
        [(float(a.success_rate[g]), float(a.mean_recovery[g])) for a in alone]
        for g in range(len(genomes))
    ]
    return 100.0 * success.mean(axis=1), recovery.mean(axis=1), per


@pytest.mark.parametrize("criterion", list(Criterion))
def test_mean_and_min_aggregation_by_hand(genomes: np.ndarray, criterion: Criterion) -> None:
    population = genomes[:4]
    problem = sim.make_problem("online", scenario=TERRAINS, rules=RULES)
    fitness = LocalEvaluator(problem, SMALL_GRID).evaluate(population)
    mean_success, mean_recovery, per = _hand(population)

    mean = fitness.aggregated(Aggregate.MEAN, criterion)
    assert mean.success_rate.tobytes() == mean_success.tobytes()
    assert mean.mean_recovery.tobytes() == mean_recovery.tobytes()

    worst = fitness.aggregated(Aggregate.MIN, criterion)
    for g, terrains in enumerate(per):
        if criterion is Criterion.SUCCESS_RATE:  # lowest success, then highest recovery
            expected = min(terrains, key=lambda f: (f[0], -f[1]))
        else:  # highest recovery, then lowest success
            expected = max(terrains, key=lambda f: (f[1], -f[0]))
        assert (worst.success_rate[g], worst.mean_recovery[g]) == expected
    assert np.array_equal(worst.per_terrain()[0], fitness.per_terrain()[0])


def test_min_ties_follow_the_criterion() -> None:
    """Two terrains with equal success: the one with the higher recovery is the worse."""
    fitness = Fitness(
        np.array([50.0]),
        np.array([5.0]),
        np.array([[40.0, 40.0, 60.0]]),
        np.array([[3.0, 7.0, 1.0]]),
    )
    by_success = fitness.aggregated("min", "success_rate")
    assert (by_success.success_rate[0], by_success.mean_recovery[0]) == (40.0, 7.0)
    by_recovery = fitness.aggregated("min", "recovery_time")
    assert (by_recovery.success_rate[0], by_recovery.mean_recovery[0]) == (40.0, 7.0)
    flat = Fitness(np.array([40.0]), np.array([7.0]))
    assert flat.aggregated("min", "success_rate") is flat


@pytest.mark.parametrize("aggregate", list(Aggregate))
def test_the_best_carries_each_terrain_as_sim_evaluate_alone(aggregate: Aggregate) -> None:
    settings = _settings(aggregate=aggregate)
    state = evolve(settings, CachingEvaluator(LocalEvaluator(settings.problem(), settings.grid)))
    assert state.best is not None and state.best.terrains is not None
    record = best_record(settings, state)
    assert [t.step_height for t in record.terrains] == list(HEIGHTS)
    genome = np.array(record.genome)
    for terrain in record.terrains:
        alone = _alone(genome, terrain.step_height)
        assert terrain.success_rate == float(alone.success_rate[0])
        assert terrain.mean_recovery == float(alone.mean_recovery[0])
    figures = [(t.success_rate, t.mean_recovery) for t in record.terrains]
    if aggregate is Aggregate.MIN:
        assert (record.success_rate, record.mean_recovery) == min(
            figures, key=lambda f: (f[0], -f[1])
        )
    else:
        assert record.success_rate == pytest.approx(np.mean([f[0] for f in figures]))
    for stats in state.history:
        assert stats.terrains is not None and len(stats.terrains) == len(HEIGHTS)
        alone = [_alone(np.array(stats.best_genome), h) for h in HEIGHTS]
        assert [t.success_rate for t in stats.terrains] == [float(a.success_rate[0]) for a in alone]


def test_a_terrain_set_run_resumes_from_its_checkpoint_exactly(tmp_path: object) -> None:
    settings = _settings(aggregate=Aggregate.MIN)
    whole = evolve(settings, CachingEvaluator(LocalEvaluator(settings.problem(), settings.grid)))
    path = tmp_path / "run.ckpt.json"  # type: ignore[operator]
    first = evolve(
        dataclasses.replace(settings, generations=1),
        LocalEvaluator(settings.problem(), settings.grid),
    )
    save_checkpoint(path, settings, first)
    loaded_settings, loaded = load_checkpoint(path)
    assert loaded_settings == settings and loaded == first
    document = json.loads(path.read_text())
    assert document["settings"]["scenario"]["step_heights"] == list(HEIGHTS)
    assert document["settings"]["aggregate"] == "min"
    assert len(document["state"]["fitness"]["terrain_success_rate"][0]) == len(HEIGHTS)
    resumed = evolve(
        loaded_settings, LocalEvaluator(settings.problem(), settings.grid), state=loaded
    )
    assert resumed.to_json() == whole.to_json()
    assert GAState.from_json(whole.to_json()) == whole


def test_a_single_terrain_run_records_one_terrain() -> None:
    settings = small_settings(generations=2, population=4)
    assert "aggregate" not in settings.to_dict()
    assert "step_heights" not in settings.to_dict()["scenario"]
    state = evolve(settings, LocalEvaluator(settings.problem(), settings.grid))
    record = best_record(settings, state)
    assert [(t.step_height, t.success_rate, t.mean_recovery) for t in record.terrains] == [
        (0.0, record.success_rate, record.mean_recovery)
    ]
    assert "terrain_success_rate" not in state.to_dict()["fitness"]
    old = state.to_dict()
    del old["best"]["terrains"]
    for entry in old["history"]:
        del entry["terrains"]
    before = GAState.from_dict(old)  # a state from before terrain sets
    assert before.to_dict() == old
    assert best_record(settings, before).terrains == record.terrains


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"step_heights": ()}, "must hold in [1, 16] values, got 0"),
        ({"step_heights": tuple(range(17))}, "must hold in [1, 16] values, got 17"),
        ({"step_heights": (0.0, float("nan"))}, "values must be finite"),
        ({"step_heights": (-0.5,), "step_height": -1.0}, "step_height and Scenario.step_heights"),
    ],
)
def test_scenario_refuses_bad_terrain_sets(changes: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        sim.Scenario(**changes)  # type: ignore[arg-type]


def test_one_lane_is_traced_on_one_terrain() -> None:
    with pytest.raises(ValueError, match="one terrain"):
        sim.trace(None, (69.0, 26_000.0), "online", scenario=TERRAINS)
    with pytest.raises(ValueError, match="step_height"):
        problem = sim.make_problem("online", scenario=TERRAINS)
        sim.evaluate_lanes(
            sim.genome.BASELINE, np.array([0]), np.array([69.0]), np.array([2e4]), problem
        )
