"""``make bench`` (GA part): one paper-scale generation on the local evaluator and on Ray.

One generation = evaluating the benchmark population of 50 rule sets (``benchmarks.run``'s mix
of good and random ones) over SPEC's default grid (1,600 starts, t_max 100 s, dt 1 ms, shortcut
on, as evolution runs), without the cache. Prints the median of ``--repeats`` timings per
evaluator and the Ray speed-up over local.
"""

from __future__ import annotations

import argparse
import statistics
import time

import ray

import sim
from benchmarks.run import population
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", default="online,offline")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--ray-cpus", type=int, default=2)
    args = parser.parse_args()
    grid = sim.Grid()
    print(f"GA generation: 50 rule sets x {grid.size} starts, median of {args.repeats}")
    print(f"{'mode':8} {'local s':>8} {'ray s':>8} {'speed-up':>8}")
    ray.init(address="local", num_cpus=args.ray_cpus, include_dashboard=False, log_to_driver=False)
    try:
        for mode in args.modes.split(","):
            problem = sim.make_problem(mode)
            local = time_generation(LocalEvaluator(problem, grid), mode, args.repeats)
            remote = time_generation(RayEvaluator(problem, grid), mode, args.repeats)
            print(f"{mode:8} {local:8.1f} {remote:8.1f} {local / remote:8.2f}")
    finally:
        ray.shutdown()


if __name__ == "__main__":
    main()
