"""``make bench`` (GA part): one paper-scale generation, local and on Ray.

    python -m benchmarks.ga --old 0af8cd3

One generation = evaluating the benchmark population of 50 rule sets (``benchmarks.run``'s mix
of good and random ones) over SPEC's default grid (1,600 starts, t_max 100 s, dt 1 ms, shortcut
on, as evolution runs), without the cache. Prints the median of ``--repeats`` timings for the
local evaluator on one thread and on all threads, and for Ray on ``--ray-cpus`` CPUs with
``--chunks-per-cpu`` chunks per CPU (1, 2 and 4), and each one's speed-up over local on one
thread. ``--old REV`` runs the same on that revision's kernel (whose local evaluator has one
thread; Ray with its default of one chunk per CPU) in a child process.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import ray

import sim
from benchmarks.old import run_json
from benchmarks.run import population, use_threads, warm_up
from worker.evaluators import Evaluator, LocalEvaluator, RayEvaluator


def time_generation(evaluator: Evaluator, mode: str, repeats: int) -> float:
    """Median wall seconds of ``repeats`` evaluations of the benchmark population."""
    genomes = population(mode)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        evaluator.evaluate(genomes)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def measure(
    modes: list[str], repeats: int, ray_cpus: int, chunks_per_cpu: list[int]
) -> dict[str, dict[str, float]]:
    """{mode: {setting: median s}}; settings 'local 1 thread', 'local all threads' (when the
    kernel has threads), 'ray N/cpu'."""
    grid = sim.Grid()
    figures: dict[str, dict[str, float]] = {}
    ray.init(address="local", num_cpus=ray_cpus, include_dashboard=False, log_to_driver=False)
    try:
        for mode in modes:
            problem = sim.make_problem(mode)
            row: dict[str, float] = {}
            use_threads(1)
            row["local 1 thread"] = time_generation(LocalEvaluator(problem, grid), mode, repeats)
            if hasattr(sim, "set_threads"):
                use_threads(None)
                local = LocalEvaluator(problem, grid)
                row["local all threads"] = time_generation(local, mode, repeats)
            for per_cpu in chunks_per_cpu:
                remote = RayEvaluator(problem, grid, chunks_per_cpu=per_cpu)
                remote.evaluate(population(mode)[:1])  # workers up, kernel loaded
                row[f"ray {per_cpu}/cpu"] = time_generation(remote, mode, repeats)
            figures[mode] = row
    finally:
        ray.shutdown()
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", default="online,offline")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--ray-cpus", type=int, default=2)
    parser.add_argument("--chunks-per-cpu", default="1,2,4")
    parser.add_argument("--old", metavar="REV", help="also run REV's kernel, side by side")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    warm_up()
    per_cpu = [int(c) for c in args.chunks_per_cpu.split(",")]
    new = measure(args.modes.split(","), args.repeats, args.ray_cpus, per_cpu)
    if args.json:
        print(json.dumps(new))
        return
    forwarded = ["--modes", args.modes, "--repeats", str(args.repeats)]
    forwarded += ["--ray-cpus", str(args.ray_cpus), "--chunks-per-cpu", "1"]
    old = run_json("benchmarks.ga", forwarded, args.old) if args.old else {}
    print(f"GA generation: 50 rule sets x {sim.Grid().size} starts, median of {args.repeats}")
    print(f"{'mode':8} {'evaluator':18} {'wall s':>8} {'vs local 1 thread':>18}")
    for label, figures in (("", new), ("old ", old)):
        for mode, row in figures.items():
            base = row["local 1 thread"]
            for setting, wall in row.items():
                print(f"{mode:8} {label + setting:18} {wall:8.2f} {base / wall:17.2f}×")


if __name__ == "__main__":
    main()
