"""SPEC §6: the periodic-gait shortcut changes no per-start result."""

from __future__ import annotations

import numpy as np
import pytest

import sim

GRID = sim.Grid(sim.Axis(40, 85, 7), sim.Axis(8_000, 70_000, 7))
# Rule sets that reach periodic gaits (hand-picked: slow learners and a strong angle rule) and
# random ones.
PICKED = np.array(
    [
        [0, 0, 0, 0.10, 0.42, 1, 1, 1, 0.50, 0.50],
        [1, 1, 1, 0.20, 0.30, 0, 0, 0, 0.05, 0.05],
        [0, 0, 1, 0.05, 0.10, 1, 0, 0, 0.02, 0.02],
    ]
)


def _random(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    g = np.empty((n, 10))
    g[:, [0, 1, 2, 5, 6, 7]] = rng.integers(0, 2, (n, 6))
    g[:, [3, 4, 8, 9]] = rng.uniform(0.01, 0.99, (n, 4))
    return g


GENOMES = np.vstack([PICKED, _random(3, seed=11)])


def _compare(mode: str, scenario: sim.Scenario, genomes: np.ndarray | None) -> sim.Evaluation:
    slow = sim.evaluate(genomes, mode, grid=GRID, scenario=scenario)
    fast = sim.evaluate(
        genomes, mode, grid=GRID, scenario=sim.Scenario(**{**vars(scenario), "shortcut": True})
    )
    # Discrete results are identical. The skip starts from an apex state that repeats only to
    # SPEC §6's 1e-9 and extrapolates t and x over whole strides, so continuous results after a
    # skip (a terrain step, the distance at t_max) agree to ~1e-8 relative, not to the last bit.
    np.testing.assert_array_equal(fast.success, slow.success)
    np.testing.assert_array_equal(fast.episodes, slow.episodes)
    np.testing.assert_allclose(fast.recovery, slow.recovery, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(fast.alpha, slow.alpha, rtol=1e-7)
    np.testing.assert_allclose(fast.k, slow.k, rtol=1e-7)
    np.testing.assert_allclose(fast.distance, slow.distance, rtol=1e-7)
    assert fast.hops < slow.hops  # it did skip
    return slow


@pytest.mark.parametrize("mode", ["online", "offline"])
@pytest.mark.parametrize("step_height", [0.0, -0.5])
def test_shortcut_is_exact(mode: str, step_height: float) -> None:
    scenario = sim.Scenario(t_max=60.0, step_height=step_height, step_time=30.0, shortcut=False)
    genomes = GENOMES if mode == "online" else GENOMES[:4]  # offline runs up to 100 episodes
    slow = _compare(mode, scenario, genomes)
    assert slow.success.any() and not slow.success.all()


def test_shortcut_is_exact_for_the_baseline_with_a_step_up() -> None:
    _compare("online", sim.Scenario(t_max=60.0, step_height=0.02, step_time=20.0,
                                    shortcut=False), None)  # fmt: skip
