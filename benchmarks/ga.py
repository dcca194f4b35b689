"""``make bench`` (GA part): one paper-scale generation, local and on Ray.

    python -m benchmarks.ga --old 0af8cd3

One generation = evaluating the benchmark population of 50 rule sets (``benchmarks.run``'s mix
of good and random ones) over SPEC's default grid (1,600 starts, t_max 100 s, dt 1 ms, shortcut
on, as evolution runs), without the cache. Prints the median of ``--repeats`` timings for the
local evaluator on one thread and on all threads, and for Ray on ``--ray-cpus`` CPUs: the
default (one task holding the node's CPUs), two such tasks, and ``--ray-cpus`` one-CPU tasks
(``cpus_per_task=1``) with 1 or 2 chunks each; and each one's speed-up over local on one
thread. ``--old REV`` runs the same on that revision's kernel (whose local evaluator has one
thread; Ray with its default of one chunk per CPU) in a child process.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

import sim
from benchmarks.old import run_json
from benchmarks.run import population, use_threads, warm_up
from worker.evaluators import Evaluator, LocalEvaluator, RayEvaluator
from worker.raycluster import ray_started

#: The Ray settings measured: label -> RayEvaluator options.
RAY_SETTINGS: dict[str, dict[str, int]] = {
    "ray 1 task/node": {},
    "ray 2 tasks/node": {"chunks_per_task": 2},
    "ray 1-CPU tasks": {"cpus_per_task": 1},
    "ray 1-CPU x2": {"cpus_per_task": 1, "chunks_per_task": 2},
}


def measure(modes: list[str], repeats: int, ray_cpus: int) -> dict[str, dict[str, float]]:
    """{mode: {setting: median s}}; settings 'local 1 thread', 'local all threads' (when the
    kernel has threads) and those of :data:`RAY_SETTINGS`.

    Each Ray setting gets a fresh local Ray (its worker processes started and the kernel
    loaded by one untimed evaluation), and takes turns with the local settings, one
    evaluation each per round, so that a slow spell of the machine falls on all of them alike.
    The local figures are medians over all rounds; ``<setting> paired`` is the median, over
    rounds, of local 1 thread's wall / the setting's wall in the same round (a speed-up less
    disturbed by the machine's drift than the ratio of medians)."""
    grid = sim.Grid()
    figures: dict[str, dict[str, float]] = {}
    for mode in modes:
        problem, genomes = sim.make_problem(mode), population(mode)
        local = LocalEvaluator(problem, grid)
        locals_: dict[str, int | None] = {"local 1 thread": 1}
        if hasattr(sim, "set_threads"):
            locals_["local all threads"] = None
        times: dict[str, list[float]] = {label: [] for label in [*locals_, *RAY_SETTINGS]}
        paired: dict[str, list[float]] = {label: [] for label in [*locals_, *RAY_SETTINGS]}
        for label, options in RAY_SETTINGS.items():
            with ray_started(ray_cpus):
                remote = RayEvaluator(problem, grid, **options)
                remote.evaluate(genomes)  # warm-up
                for _ in range(repeats):
                    for name, threads in locals_.items():
                        use_threads(threads)
                        times[name].append(_timed(local, genomes))
                        paired[name].append(times["local 1 thread"][-1] / times[name][-1])
                    use_threads(None)
                    times[label].append(_timed(remote, genomes))
                    paired[label].append(times["local 1 thread"][-1] / times[label][-1])
        figures[mode] = {label: statistics.median(t) for label, t in times.items()}
        figures[mode] |= {f"{label} paired": statistics.median(r) for label, r in paired.items()}
    return figures


def _timed(evaluator: Evaluator, genomes: np.ndarray) -> float:
    """Wall seconds of one evaluation."""
    start = time.perf_counter()
    evaluator.evaluate(genomes)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--modes", default="online,offline")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--ray-cpus", type=int, default=2)
    parser.add_argument("--old", metavar="REV", help="also run REV's kernel, side by side")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    warm_up()
    new = measure(args.modes.split(","), args.repeats, args.ray_cpus)
    if args.json:
        print(json.dumps(new))
        return
    forwarded = ["--modes", args.modes, "--repeats", str(args.repeats)]
    forwarded += ["--ray-cpus", str(args.ray_cpus), "--chunks-per-cpu", "1"]
    old = run_json("benchmarks.ga", forwarded, args.old) if args.old else {}
    print(f"GA generation: 50 rule sets x {sim.Grid().size} starts, median of {args.repeats}")
    print(f"{'mode':8} {'evaluator':22} {'wall s':>8} {'vs local 1 thread':>18} {'paired':>7}")
    for label, figures in (("", new), ("old ", old)):
        for mode, row in figures.items():
            base = row["local 1 thread"]
            for setting, wall in row.items():
                if setting.endswith(" paired"):
                    continue
                pair = f"{row[setting + ' paired']:6.2f}×" if setting + " paired" in row else ""
                print(f"{mode:8} {label + setting:22} {wall:8.2f} {base / wall:17.2f}× {pair:>7}")


if __name__ == "__main__":
    main()
