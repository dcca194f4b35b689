"""The generation loop: what a generation is, the best-so-far, determinism, state and resume."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import sim
from worker.evaluators import CachingEvaluator, LocalEvaluator
from worker.fitness import Criterion, Fitness
from worker.ga import EvolutionSettings, evolve, initial_state, step
from worker.operators import rank
from worker.state import GAState, load_checkpoint, save_checkpoint

SettingsFactory = Callable[..., EvolutionSettings]


class FakeEvaluator:
    """A fast, deterministic stand-in with many ties; records every population it is given."""

    def __init__(self) -> None:
        self.calls: list[np.ndarray] = []

    def evaluate(self, genomes: np.ndarray) -> Fitness:
        self.calls.append(np.array(genomes))
        real = genomes[:, [3, 4, 8, 9]]
        success = 6.25 * np.floor(16 * real.mean(axis=1))
        recovery = 100.0 - 10.0 * genomes[:, [0, 1, 2]].sum(axis=1) - real[:, 0]
        return Fitness(success, recovery)


def _local(settings: EvolutionSettings) -> CachingEvaluator:
    return CachingEvaluator(LocalEvaluator(settings.problem(), settings.grid))


@pytest.mark.parametrize("criterion", ["success_rate", "recovery_time"])
def test_a_run_of_g_generations_evaluates_g_populations(
    small_settings: SettingsFactory, criterion: str
) -> None:
    settings = small_settings(generations=5, population=12, criterion=criterion)
    fake = FakeEvaluator()
    seen: list[int] = []
    state = evolve(settings, fake, on_generation=lambda s: seen.append(s.generation))

    assert len(fake.calls) == 5 and seen == [1, 2, 3, 4, 5]
    assert state.generation == 5
    assert [h.generation for h in state.history] == [0, 1, 2, 3, 4]
    assert np.array_equal(fake.calls[0], initial_state(settings).population)
    assert state.evaluated is not None
    assert np.array_equal(state.evaluated, fake.calls[-1])
    assert state.fitness is not None
    assert state.fitness.equals(FakeEvaluator().evaluate(fake.calls[-1]))
    assert state.population.shape == (12, 10)  # generation 5, bred, never evaluated

    # The best-so-far is the best of everything evaluated, the earliest on a full tie.
    everything = np.concatenate(fake.calls)
    fitness = FakeEvaluator().evaluate(everything)
    top = rank(fitness.success_rate, fitness.mean_recovery, criterion=criterion)[0]
    assert state.best is not None
    assert np.array_equal(state.best.genome, everything[top])
    assert state.best.success_rate == fitness.success_rate[top]
    assert state.best.mean_recovery == fitness.mean_recovery[top]
    assert state.best.generation == top // 12

    # Elites survive, so each generation's best is at least as good as the one before.
    for before, after in itertools.pairwise(state.history):
        pair = rank(
            np.array([after.best_success_rate, before.best_success_rate]),
            np.array([after.best_mean_recovery, before.best_mean_recovery]),
            criterion=criterion,
        )
        assert pair[0] == 0
    for record, population in zip(state.history, fake.calls, strict=True):
        f = FakeEvaluator().evaluate(population)
        assert record.mean_success_rate == np.mean(f.success_rate)
        assert record.median_mean_recovery == np.median(f.mean_recovery)


def test_zero_generations_evaluate_nothing(small_settings: SettingsFactory) -> None:
    fake = FakeEvaluator()
    state = evolve(small_settings(generations=0), fake)
    assert fake.calls == [] and state.generation == 0 and state.best is None
    assert state == initial_state(small_settings(generations=0))


def test_resume_from_every_generation_in_process(small_settings: SettingsFactory) -> None:
    settings = small_settings(generations=6)
    whole = evolve(settings, FakeEvaluator()).to_json()
    for k in range(7):
        part = evolve(EvolutionSettings(**{**vars(settings), "generations": k}), FakeEvaluator())
        resumed = evolve(settings, FakeEvaluator(), state=GAState.from_json(part.to_json()))
        assert resumed.to_json() == whole, k


def test_state_json_is_exact(small_settings: SettingsFactory) -> None:
    settings = small_settings(generations=2)
    state = evolve(settings, FakeEvaluator())
    awkward = np.array([0.1 + 0.2, 1 / 3, 5e-324, 1e308, 12.5, 2.0**-30, np.nextafter(1.0, 2.0)])
    awkward = np.concatenate([awkward, np.linspace(0.0, 1.0, 10)[: len(state.population) - 7]])
    state = GAState(
        generation=state.generation,
        population=state.population,
        rng_state=state.rng_state,
        evaluated=state.evaluated,
        fitness=Fitness(awkward, awkward[::-1].copy()),
        best=state.best,
        history=state.history,
    )
    text = state.to_json()
    back = GAState.from_json(text)
    assert back.to_json() == text and back == state
    assert back.fitness is not None
    assert back.fitness.success_rate.tobytes() == awkward.tobytes()
    assert np.array_equal(back.population, state.population)
    assert back.rng().random(5).tobytes() == state.rng().random(5).tobytes()
    document = json.loads(text)
    assert document["format"] == "slipevo.ga-state/1"
    assert document["rng"]["bit_generator"] == "PCG64"
    assert isinstance(document["rng"]["state"], str)
    with pytest.raises(ValueError):
        GAState.from_json(json.dumps({**document, "format": "other"}))


def test_state_is_read_only(small_settings: SettingsFactory) -> None:
    state = evolve(small_settings(generations=1), FakeEvaluator())
    with pytest.raises(ValueError):
        state.population[0, 0] = 1.0
    assert state.fitness is not None
    with pytest.raises(ValueError):
        state.fitness.success_rate[0] = 1.0


def test_state_and_settings_must_agree(small_settings: SettingsFactory) -> None:
    state = initial_state(small_settings(population=10))
    with pytest.raises(ValueError):
        step(state, small_settings(population=12), FakeEvaluator())


def test_settings_round_trip() -> None:
    settings = EvolutionSettings(
        mode=sim.Mode.OFFLINE, criterion=Criterion.RECOVERY_TIME, generations=7, population=20,
        seed=99,
        grid=sim.Grid(sim.Axis(30.0, 80.0, 5), sim.Axis(1e3, 9e4, 6)),
        scenario=sim.Scenario(t_max=12.5, step_height=-0.5), adapt=sim.Adapt.ANGLE,
        rules=sim.Rules(max_episodes=42),
    )  # fmt: skip
    data = json.loads(json.dumps(settings.to_dict()))
    assert EvolutionSettings.from_dict(data) == settings
    assert data["mode"] == "offline" and data["criterion"] == "recovery_time"
    with pytest.raises(ValueError):
        EvolutionSettings(population=3)
    with pytest.raises(ValueError):
        EvolutionSettings(criterion="fastest")  # type: ignore[arg-type]


def test_same_seed_same_run_with_the_local_evaluator(small_settings: SettingsFactory) -> None:
    settings = small_settings()
    first = evolve(settings, _local(settings))
    second = evolve(settings, LocalEvaluator(settings.problem(), settings.grid))  # no cache
    assert first.to_json() == second.to_json()
    other = evolve(small_settings(seed=8), _local(settings))
    assert other.to_json() != first.to_json()


def test_extending_a_finished_run_equals_a_longer_run(small_settings: SettingsFactory) -> None:
    short = evolve(small_settings(generations=2), FakeEvaluator())
    longer = evolve(small_settings(generations=4), FakeEvaluator(), state=short)
    assert longer.to_json() == evolve(small_settings(generations=4), FakeEvaluator()).to_json()


RESUME_SCRIPT = textwrap.dedent(
    """
    import sys
    from worker.evaluators import CachingEvaluator, LocalEvaluator
    from worker.ga import evolve
    from worker.state import load_checkpoint

    settings, state = load_checkpoint(sys.argv[1])
    evaluator = CachingEvaluator(LocalEvaluator(settings.problem(), settings.grid))
    final = evolve(settings, evaluator, state=state)
    with open(sys.argv[2], "w") as out:
        out.write(final.to_json())
    """
)


def test_resume_in_a_new_process(small_settings: SettingsFactory, tmp_path: Path) -> None:
    settings = small_settings(generations=4)
    whole = evolve(settings, _local(settings))

    checkpoints: list[int] = []

    def checkpoint(state: GAState) -> None:
        checkpoints.append(state.generation)
        save_checkpoint(tmp_path / "run.json", settings, state)
        if state.generation == 2:
            raise KeyboardInterrupt  # the run is interrupted after generation 1 (the second)

    with pytest.raises(KeyboardInterrupt):
        evolve(settings, _local(settings), on_generation=checkpoint)
    assert checkpoints == [1, 2]
    loaded_settings, loaded = load_checkpoint(tmp_path / "run.json")
    assert loaded_settings == settings and loaded.generation == 2

    out = tmp_path / "final.json"
    subprocess.run(
        [sys.executable, "-c", RESUME_SCRIPT, str(tmp_path / "run.json"), str(out)],
        check=True, timeout=120,
    )  # fmt: skip
    resumed = GAState.from_json(out.read_text())
    assert resumed.generation == 4
    assert resumed.to_json() == whole.to_json()
    assert resumed.best == whole.best


@pytest.mark.parametrize(
    ("mode", "criterion", "t_max"),
    [
        ("online", "success_rate", 8.0),
        ("offline", "success_rate", 3.0),
        ("offline", "recovery_time", 3.0),
    ],
)
def test_evolution_improves_on_the_initial_population(
    small_settings: SettingsFactory, mode: str, criterion: str, t_max: float
) -> None:
    # With these settings the best-so-far beat generation 0's best for all of seeds 0–9 (success
    # rate criterion, in both modes) when the test was written; seed 0 is tested.
    settings = small_settings(
        mode=mode, criterion=criterion, population=12, generations=4, seed=0,
        scenario=sim.Scenario(t_max=t_max),
    )  # fmt: skip
    state = evolve(settings, _local(settings))
    initial = state.history[0]
    assert state.best is not None
    order = rank(
        np.array([initial.best_success_rate, state.best.success_rate]),
        np.array([initial.best_mean_recovery, state.best.mean_recovery]),
        criterion=criterion,
    )
    assert order[0] == 1, (initial, state.best)  # strictly better under the criterion
    assert state.best.generation > 0
