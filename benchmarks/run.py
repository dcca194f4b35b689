"""``make bench`` (kernel): lane-hops per second on the benchmark population.

    python -m benchmarks.run --old 0af8cd3        # this kernel and the lockstep one, one thread

A fixed population of 50 rule sets per mode — the 10 good ones of ``good_genomes.json`` and 40
random ones (seed 0) — on SPEC's default grid (1,600 starts, t_max 100 s, dt 1 ms), online and
offline, with and without the periodic-gait shortcut, on ``--threads`` threads (default 1). A
lane-hop is one stance phase integrated; strides the shortcut skips are not counted. The first
call (which compiles or loads the kernel) is not timed. ``--old REV`` runs the same in a child
process on that revision's kernel (:mod:`benchmarks.old`) and prints both and their ratio.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

import sim
from benchmarks.old import ratio, run_json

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


def use_threads(count: int | None) -> None:
    """Run kernel calls on ``count`` threads (a kernel without threads runs on one anyway)."""
    if hasattr(sim, "set_threads"):
        sim.set_threads(count)


def warm_up() -> None:
    """Compile or load the kernel, so that timings leave it out."""
    sim.evaluate(None, "online", grid=sim.Grid(sim.Axis(60, 70, 2), sim.Axis(2e4, 3e4, 2)))


def bench_kernel(
    mode: str, shortcut: bool, grid: sim.Grid, genomes: np.ndarray | None = None
) -> dict[str, Any]:
    genomes = population(mode) if genomes is None else genomes
    start = time.perf_counter()
    ev = sim.evaluate(genomes, mode, grid=grid, scenario=sim.Scenario(shortcut=shortcut))
    wall = time.perf_counter() - start
    return {
        "mode": mode,
        "shortcut": shortcut,
        "wall_s": wall,
        "lane_hops": ev.hops,
        "hops_per_s": ev.hops / wall,
        "mean_success_rate": float(ev.success_rate.mean()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", default="online,offline")
    parser.add_argument("--shortcut", default="off,on", help="off, on or off,on")
    parser.add_argument("--threads", type=int, default=1, help="0: all cores")
    parser.add_argument("--quick", action="store_true", help="a 10x10 grid instead of 40x40")
    parser.add_argument("--population-from", metavar="CHECKPOINT", help="an evolved population")
    parser.add_argument("--old", metavar="REV", help="also run REV's kernel, side by side")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args()
    grid = sim.Grid(sim.Axis(20, 90, 10), sim.Axis(2000, 80000, 10)) if args.quick else sim.Grid()
    genomes = None
    if args.population_from:
        args.modes, genomes = checkpoint_population(args.population_from)
    use_threads(args.threads or None)
    warm_up()
    rows = [
        bench_kernel(mode, shortcut == "on", grid, genomes)
        for mode in args.modes.split(",")
        for shortcut in args.shortcut.split(",")
    ]
    if args.json:
        print(json.dumps(rows))
        return
    old = []
    if args.old:
        forwarded = ["--modes", args.modes, "--shortcut", args.shortcut]
        forwarded += ["--threads", str(args.threads)] + (["--quick"] if args.quick else [])
        if args.population_from:
            forwarded += ["--population-from", str(Path(args.population_from).resolve())]
        old = run_json("benchmarks.run", forwarded, args.old)
    size = 50 if genomes is None else len(genomes)
    threads = args.threads or "all"
    print(
        f"kernel: {size} rule sets x {grid.size} starts, t_max 100 s, dt 1 ms, {threads} thread(s)"
    )
    head = (
        f"{'mode':8} {'shortcut':8} {'wall s':>8} {'lane-hops':>11} {'hops/s':>10} {'success %':>9}"
    )
    print(head + (f" {'old wall s':>10} {'old hops/s':>10} {'speed-up':>8}" if old else ""))
    for i, r in enumerate(rows):
        line = (
            f"{r['mode']:8} {'on' if r['shortcut'] else 'off':8} {r['wall_s']:8.2f} "
            f"{r['lane_hops']:11d} {r['hops_per_s']:10.3g} {r['mean_success_rate']:9.2f}"
        )
        if old:
            o = old[i]
            line += (
                f" {o['wall_s']:10.1f} {o['hops_per_s']:10.3g} {ratio(o['wall_s'], r['wall_s']):>8}"
            )
        print(line)


if __name__ == "__main__":
    main()
