"""Where a kernel call's time goes: the RK4 stepping (bulk vs tail) against the event handlers.

    python -m benchmarks.profile_kernel --mode offline --genomes 20 --grid 20

Runs ``sim.evaluate`` on the first ``--genomes`` rule sets of the benchmark population (the good
ones first) and reports wall time, lane-hops, the number of loop iterations (RK4 steps of the
whole pool), the CPU time spent in ``Stepper.step`` split by pool size (the tail: fewer than 256
lanes), and in the event handlers. Timers wrap methods from outside, so the script measures any
version of ``sim`` on the import path.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import numpy as np

import sim
from benchmarks.run import population
from sim import kernel, stance

TAIL = 256  # lanes: below this a step costs its NumPy call overhead whatever the count


def instrument() -> dict[str, float]:
    """Wrap the stepper and handlers with timers; returns the dict they accumulate into."""
    acc: dict[str, float] = defaultdict(float)
    step, handle = stance.Stepper.step, kernel._Kernel._handle_held

    def timed_step(self, state, out, w, wl0, n):  # type: ignore[no-untyped-def]
        t0 = time.process_time()
        flags = step(self, state, out, w, wl0, n)
        dt = time.process_time() - t0
        part = "tail" if n < TAIL else "bulk"
        acc[f"step_{part}_s"] += dt
        acc[f"step_{part}_n"] += 1
        acc["lane_steps"] += n
        return flags

    def timed_handle(self):  # type: ignore[no-untyped-def]
        t0 = time.process_time()
        handle(self)
        acc["handlers_s"] += time.process_time() - t0
        acc["handler_runs"] += 1

    stance.Stepper.step = timed_step  # type: ignore[method-assign]
    kernel._Kernel._handle_held = timed_handle  # type: ignore[method-assign]
    return acc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mode", default="offline")
    parser.add_argument("--genomes", type=int, default=20)
    parser.add_argument("--grid", type=int, default=20, help="angles = stiffnesses per axis")
    parser.add_argument("--no-shortcut", action="store_true")
    parser.add_argument("--no-timers", action="store_true", help="wall time only")
    args = parser.parse_args()
    genomes = population(args.mode)[: args.genomes]
    grid = sim.Grid(sim.Axis(20, 90, args.grid), sim.Axis(2000, 80000, args.grid))
    acc = {} if args.no_timers else instrument()
    t0, c0 = time.perf_counter(), time.process_time()
    ev = sim.evaluate(
        genomes, args.mode, grid=grid, scenario=sim.Scenario(shortcut=not args.no_shortcut)
    )
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    print(
        f"{args.mode} {len(genomes)}x{grid.size} wall {wall:.2f} s cpu {cpu:.2f} s hops {ev.hops}"
    )
    print(f"  success {ev.success_rate.mean():.4f} recovery {ev.mean_recovery.mean():.6f}")
    print(f"  episodes {int(np.sum(ev.episodes))}")
    for key in sorted(acc):
        print(f"  {key:14} {acc[key]:.6g}")
    if acc:
        steps = acc["step_bulk_n"] + acc["step_tail_n"]
        rest = cpu - acc["step_bulk_s"] - acc["step_tail_s"] - acc["handlers_s"]
        print(f"  steps {steps:.0f}  loop-other {rest:.3f} s ({1e6 * rest / steps:.2f} us/step)")
        if acc["step_tail_n"]:
            print(f"  tail us/step {1e6 * acc['step_tail_s'] / acc['step_tail_n']:.2f}")


if __name__ == "__main__":
    main()
