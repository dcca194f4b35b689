"""Same inputs, bit-identical outputs; and a lane's outcome does not depend on its neighbours."""

from __future__ import annotations

import importlib
import itertools
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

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
    g_idx, alpha0, k0, _ = sim.lanes(genomes, GRID, (0.0,))
    whole = sim.evaluate_lanes(genomes, g_idx, alpha0, k0, problem)
    cuts = [0, 7, 50, 51, 120, g_idx.size]
    parts = [
        sim.evaluate_lanes(genomes, g_idx[a:b], alpha0[a:b], k0[a:b], problem)
        for a, b in itertools.pairwise(cuts)
    ]
    for name in ("success", "recovery", "alpha", "k", "distance", "episodes", "hops"):
        joined = np.concatenate([getattr(p, name) for p in parts])
        assert joined.tobytes() == getattr(whole, name).tobytes(), name


def _outcome_bytes(threads: int | None) -> list[bytes]:
    genomes = _genomes()
    problem = sim.make_problem("offline", scenario=sim.Scenario(t_max=30.0))
    g_idx, alpha0, k0, _ = sim.lanes(genomes, GRID, (0.0,))
    out = sim.evaluate_lanes(genomes, g_idx, alpha0, k0, problem, threads=threads)
    return [getattr(out, f).tobytes() for f in ("success", "recovery", "alpha", "k", "distance")]


def test_any_thread_count_gives_bit_identical_lanes() -> None:
    """Lanes are spread over threads (and over the slots of each thread) differently for every
    thread count; the results are the same to the last bit. More threads than this machine has
    cores run in a child process with NUMBA_NUM_THREADS raised."""
    one = _outcome_bytes(1)
    assert _outcome_bytes(2) == one
    code = (
        "import pickle, sys\n"
        "from test_determinism import _outcome_bytes\n"
        "sys.stdout.buffer.write(pickle.dumps([_outcome_bytes(n) for n in (3, 5, None)]))\n"
    )
    env = {**os.environ, "NUMBA_NUM_THREADS": "5", "PYTHONPATH": str(Path(__file__).parent)}
    child = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, check=True, timeout=600
    )
    assert pickle.loads(child.stdout) == [one, one, one]


def test_lanes_beyond_one_call_run_in_several_with_the_same_results(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """evaluate_lanes splits more than LANES_PER_CALL lanes into calls of at most that many."""
    whole = _outcome_bytes(None)
    calls: list[int] = []
    module = importlib.import_module("sim.evaluation")  # where evaluate_lanes is defined
    run_lanes = module.run_lanes

    def counted(genes: np.ndarray, index: np.ndarray, *args: object) -> sim.Outcome:
        calls.append(len(index))
        return run_lanes(genes, index, *args)

    monkeypatch.setattr(module, "LANES_PER_CALL", 7)
    monkeypatch.setattr(module, "run_lanes", counted)
    assert _outcome_bytes(None) == whole
    assert max(calls) == 7 and sum(calls) == len(_genomes()) * GRID.size
