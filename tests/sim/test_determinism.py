"""Same inputs, bit-identical outputs; and a lane's outcome does not depend on its neighbours."""

from __future__ import annotations

import itertools

import numpy as np

import sim

GRID = sim.Grid(sim.Axis(30, 85, 6), sim.Axis(5_000, 75_000, 6))


def _genomes() -> np.ndarray:
    rng = np.random.default_rng(3)
    g = np.empty((5, 10))
    g[:, [0, 1, 2, 5, 6, 7]] = rng.integers(0, 2, (5, 6))
    g[:, [3, 4, 8, 9]] = rng.uniform(0.01, 0.99, (5, 4))
    return g


def _fields(ev: sim.Evaluation) -> list[np.ndarray]:
    return [ev.success, ev.recovery, ev.alpha, ev.k, ev.distance, ev.episodes]


def test_repeated_evaluation_is_bit_identical() -> None:
    for mode in ("online", "offline"):
        a = sim.evaluate(_genomes(), mode, grid=GRID, scenario=sim.Scenario(t_max=30.0))
        b = sim.evaluate(_genomes(), mode, grid=GRID, scenario=sim.Scenario(t_max=30.0))
        for x, y in zip(_fields(a), _fields(b), strict=True):
            assert x.tobytes() == y.tobytes()


def test_chunked_lanes_equal_one_call() -> None:
    """Splitting the lanes into uneven chunks (as the Ray evaluator does) changes no bit."""
    genomes = _genomes()
    problem = sim.make_problem("online", scenario=sim.Scenario(t_max=30.0))
    g_idx, alpha0, k0 = sim.lanes(genomes, GRID)
    whole = sim.evaluate_lanes(genomes, g_idx, alpha0, k0, problem)
    cuts = [0, 7, 50, 51, 120, g_idx.size]
    parts = [
        sim.evaluate_lanes(genomes, g_idx[a:b], alpha0[a:b], k0[a:b], problem)
        for a, b in itertools.pairwise(cuts)
    ]
    for name in ("success", "recovery", "alpha", "k", "distance", "episodes", "hops"):
        joined = np.concatenate([getattr(p, name) for p in parts])
        assert joined.tobytes() == getattr(whole, name).tobytes(), name
