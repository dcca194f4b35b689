"""Kernel threads (sim.jit): ``SLIPEVO_THREADS`` holds in every thread of a process, not only the
one that imported sim (Numba's count is per thread), and a kernel call releases the GIL, so
another thread's Python work runs beside it (what a job worker running several jobs relies on).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time

import numpy as np

import sim
from worker.operators import random_genomes

CHILD = """
import json, threading
import sim
seen = {"main": sim.threads()}
def other(name, count=None):
    if count is not None:
        sim.set_threads(count)
    seen[name] = sim.threads()
for name, count in (("new", None), ("own", 1), ("next", None)):
    thread = threading.Thread(target=other, args=(name, count))
    thread.start()
    thread.join()
seen["main after"] = sim.threads()
print(json.dumps(seen))
"""


def test_slipevo_threads_holds_in_every_thread() -> None:
    env = {**os.environ, "NUMBA_NUM_THREADS": "3", "SLIPEVO_THREADS": "2"}
    child = subprocess.run(
        [sys.executable, "-c", CHILD], env=env, capture_output=True, check=True, timeout=300
    )
    seen = json.loads(child.stdout)
    assert seen == {"main": 2, "new": 2, "own": 1, "next": 2, "main after": 2}


def test_a_kernel_call_lets_other_threads_run() -> None:
    """A thread that ticks every 10 ms keeps ticking through a kernel call of about a second."""
    problem = sim.make_problem("offline", scenario=sim.Scenario(t_max=100.0))
    grid = sim.Grid(sim.Axis(20.0, 90.0, 40), sim.Axis(2_000.0, 80_000.0, 40))
    genomes = random_genomes(np.random.default_rng(5), 8)
    lanes = sim.lanes(genomes, grid, (0.0,))
    run = lambda: sim.evaluate_lanes(genomes, *lanes[:3], problem)  # noqa: E731
    run()  # compiled or loaded before the measured call
    ticks: list[float] = []
    done = threading.Event()

    def tick() -> None:
        while not done.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.01)

    ticker = threading.Thread(target=tick)
    ticker.start()
    began = time.monotonic()
    run()
    ended = time.monotonic()
    done.set()
    ticker.join()
    inside = [t for t in ticks if began < t < ended]
    assert ended - began > 0.2, "the call is too short to tell"
    assert len(inside) >= 0.3 * (ended - began) / 0.01, (len(inside), ended - began)
