"""``make bench``: kernel throughput on the paper-scale population (issue: sim performance).

A fixed population of 50 rule sets per mode — the 10 good ones of ``good_genomes.json`` and 40
random ones (seed 0) — on SPEC's default grid (1,600 starts, t_max 100 s, dt 1 ms), online and
offline, with and without the periodic-gait shortcut. Prints lane-hops per second (stance phases
integrated per wall second) and wall time per evaluation. Runs on one core (NumPy's elementwise
kernels are single-threaded).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import sim

GOOD = Path(__file__).with_name("good_genomes.json")


def population(mode: str, *, n_random: int = 40, seed: int = 0) -> np.ndarray:
    """10 good genomes for ``mode`` and ``n_random`` random ones, shape (10 + n_random, 10)."""
    good = np.array(json.loads(GOOD.read_text())[mode], dtype=float)
    rng = np.random.default_rng(seed)
    rand = np.empty((n_random, 10))
    rand[:, [0, 1, 2, 5, 6, 7]] = rng.integers(0, 2, (n_random, 6))
    rand[:, [3, 4, 8, 9]] = rng.uniform(0.01, 0.99, (n_random, 4))
    return np.vstack([good, rand])


def checkpoint_population(path: str) -> tuple[str, np.ndarray]:
    """(mode, the last evaluated generation) of a ``slipevo evolve --checkpoint`` file."""
    document = json.loads(Path(path).read_text())
    return document["settings"]["mode"], np.array(document["state"]["evaluated"], dtype=float)


def bench_kernel(
    mode: str, shortcut: bool, grid: sim.Grid, genomes: np.ndarray | None = None
) -> dict[str, float]:
    genomes = population(mode) if genomes is None else genomes
    start = time.perf_counter()
    ev = sim.evaluate(genomes, mode, grid=grid, scenario=sim.Scenario(shortcut=shortcut))
    wall = time.perf_counter() - start
    return {
        "wall_s": wall,
        "lane_hops": ev.hops,
        "hops_per_s": ev.hops / wall,
        "mean_success_rate": float(ev.success_rate.mean()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", default="online,offline")
    parser.add_argument("--quick", action="store_true", help="a 10x10 grid instead of 40x40")
    parser.add_argument(
        "--population-from", metavar="CHECKPOINT", help="an evolved population instead"
    )
    args = parser.parse_args()
    grid = sim.Grid(sim.Axis(20, 90, 10), sim.Axis(2000, 80000, 10)) if args.quick else sim.Grid()
    genomes = None
    if args.population_from:
        mode, genomes = checkpoint_population(args.population_from)
        args.modes = mode
    size = 50 if genomes is None else len(genomes)
    print(f"kernel: {size} rule sets x {grid.size} starts, t_max 100 s, dt 1 ms, one core")
    print(
        f"{'mode':8} {'shortcut':8} {'wall s':>8} {'lane-hops':>11} {'hops/s':>10} {'success %':>9}"
    )
    for mode in args.modes.split(","):
        for shortcut in (False, True):
            r = bench_kernel(mode, shortcut, grid, genomes)
            print(
                f"{mode:8} {'on' if shortcut else 'off':8} {r['wall_s']:8.1f} "
                f"{r['lane_hops']:11d} {r['hops_per_s']:10.3g} {r['mean_success_rate']:9.2f}"
            )


if __name__ == "__main__":
    main()
