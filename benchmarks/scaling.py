"""Chunk scaling: does a part of the lanes cost its part of the time?

    python -m benchmarks.scaling --old 0af8cd3

On the benchmark population (``benchmarks.run``, 80,000 lanes, shortcut on, one thread), per
mode: the wall time of all lanes and of lanes ``0::32`` (2,500 lanes), and their ratio — a
kernel whose cost follows each lane's own work gives about 1/32, the lockstep one gave 46%
online. Offline also: the three runaway lanes (5633–5635, genome 3 from 55.9° and
66,000–70,000 N/m: k drifts to ~6×10⁸ N/m, one-step stances, ~140,000 hops each) alone,
against the strided halves ``0::2`` and ``1::2`` of the lanes (the two chunks of Ray on 2 CPUs
with one chunk per CPU; each holds one or two of them).
``--old REV`` runs the same on that revision's kernel, in a child process.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import sim
from benchmarks.old import ratio, run_json
from benchmarks.run import population, use_threads, warm_up

RUNAWAY = np.array([5633, 5634, 5635])


def timed(mode: str, lanes: np.ndarray | slice) -> tuple[float, int]:
    """(wall s, lane-hops) of lanes ``lanes`` of the benchmark population."""
    genomes = population(mode)
    g_idx, alpha0, k0, _ = sim.lanes(genomes, sim.Grid(), (0.0,))
    problem = sim.make_problem(mode)
    start = time.perf_counter()
    out = sim.evaluate_lanes(genomes, g_idx[lanes], alpha0[lanes], k0[lanes], problem)
    return time.perf_counter() - start, int(out.hops.sum())


def measure(modes: list[str]) -> dict[str, dict[str, tuple[float, int]]]:
    figures: dict[str, dict[str, tuple[float, int]]] = {}
    for mode in modes:
        parts = {"all": slice(None), "0::32": slice(0, None, 32)}
        if mode == "offline":
            parts |= {"0::2": slice(0, None, 2), "1::2": slice(1, None, 2), "runaway": RUNAWAY}
        figures[mode] = {name: timed(mode, lanes) for name, lanes in parts.items()}
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", default="online,offline")
    parser.add_argument("--old", metavar="REV", help="also run REV's kernel, side by side")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    use_threads(1)
    warm_up()
    new = measure(args.modes.split(","))
    if args.json:
        print(json.dumps(new))
        return
    old = run_json("benchmarks.scaling", ["--modes", args.modes], args.old) if args.old else {}
    print("chunk scaling: benchmark population, shortcut on, one thread (wall s, lane-hops)")
    for mode, parts in new.items():
        for name, (wall, hops) in parts.items():
            line = f"{mode:8} {name:8} {wall:8.2f} s {hops:10d} hops {wall / parts['all'][0]:7.1%}"
            if old:
                o_wall = old[mode][name][0]
                line += f" | old {o_wall:8.2f} s {o_wall / old[mode]['all'][0]:7.1%}"
                line += f"  speed-up {ratio(o_wall, wall)}"
            print(line)


if __name__ == "__main__":
    main()
