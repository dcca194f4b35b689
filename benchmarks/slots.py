"""The kernel's design choice: how many lanes a thread keeps in flight (``sim.kernel.SLOTS``).

    python -m benchmarks.slots --slots 1,2,4,8,16

For each slot count, a child process compiles the kernel afresh (its own empty cache, so the
compile time is measured too) with ``SLOTS`` set to it, counts the square roots in the compiled
stance loop by kind (``vsqrtsd``: one lane, scalar; ``vsqrtpd`` on ymm/zmm registers: 4/8 lanes
in one instruction), and times the benchmark population (``benchmarks.run``) with the shortcut
on, on one thread.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from collections import Counter

from benchmarks.old import ROOT


def child(slots: int, modes: list[str]) -> dict[str, object]:
    """Runs in the child process: compile with ``slots``, inspect, time."""
    import sim
    from benchmarks.run import bench_kernel, use_threads, warm_up
    from sim import kernel

    kernel.SLOTS = slots  # a global, frozen into the code when it compiles (below)
    use_threads(1)
    start = time.perf_counter()
    warm_up()
    compile_s = time.perf_counter() - start
    asm = "".join(kernel.run_stream.inspect_asm().values())
    sqrt = Counter(f"{op} {reg}" for op, reg in re.findall(r"\b(vsqrt[sp]d)\s+%?([xyz]mm)", asm))
    rows = [bench_kernel(mode, True, sim.Grid()) for mode in modes]
    return {"slots": slots, "compile_s": compile_s, "sqrt": dict(sqrt), "rows": rows}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--slots", default="1,2,4,8,16")
    parser.add_argument("--modes", default="online,offline")
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    modes = args.modes.split(",")
    if args.child:
        print(json.dumps(child(args.child, modes)))
        return
    print("slots per thread: benchmark population, shortcut on, one thread, fresh compile")
    print(
        f"{'slots':>5} {'compile s':>9} {'mode':8} {'wall s':>7} {'hops/s':>9}  sqrt in the kernel"
    )
    for slots in map(int, args.slots.split(",")):
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(ROOT)}
            run = subprocess.run(
                [sys.executable, "-m", "benchmarks.slots", "--child", str(slots),
                 "--modes", args.modes],
                env=env, cwd=ROOT, capture_output=True, text=True, check=True,
            )  # fmt: skip
        result = json.loads(run.stdout.strip().splitlines()[-1])
        for row in result["rows"]:
            print(
                f"{slots:5d} {result['compile_s']:9.1f} {row['mode']:8} {row['wall_s']:7.2f} "
                f"{row['hops_per_s']:9.3g}  {result['sqrt']}"
            )


if __name__ == "__main__":
    main()
