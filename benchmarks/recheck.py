"""Re-evaluate a GA checkpoint's last generation and compare with the fitness it recorded.

    python -m benchmarks.recheck docs/reproduction/paper_scale/online_s1.ckpt.json --old 0af8cd3

The checkpoint of ``slipevo evolve --checkpoint`` keeps the last evaluated population and its
fitness. This evaluates that population again over the run's grid and scenario — here, and with
``--old REV`` also with that revision's kernel in a child process (:mod:`benchmarks.old`) — and
reports per kernel how many rule sets' fitness (success rate, mean recovery) equals the recorded
one to the last bit. Two kernels that agree on every rule set would have made the same run.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

import sim
from benchmarks.old import run_json


def fitness(path: str) -> dict[str, list[float]]:
    """The fitness of the checkpoint's last generation, evaluated by the ``sim`` imported here."""
    document = json.loads(Path(path).read_text())
    settings = document["settings"]
    grid = sim.Grid(*(sim.Axis(**settings["grid"][axis]) for axis in ("angles", "stiffness")))
    ev = sim.evaluate(
        np.array(document["state"]["evaluated"], dtype=float),
        settings["mode"],
        grid=grid,
        scenario=sim.Scenario(**settings["scenario"]),
        adapt=settings["adapt"],
        body=sim.Body(**settings["body"]),
        rules=sim.Rules(**settings["rules"]),
    )
    return {"success_rate": ev.success_rate.tolist(), "mean_recovery": ev.mean_recovery.tolist()}


def same(recorded: dict[str, Any], got: dict[str, list[float]]) -> int:
    """Rule sets whose success rate and mean recovery both equal the recorded ones exactly."""
    rates = np.array(got["success_rate"]) == np.array(recorded["success_rate"])
    recoveries = np.array(got["mean_recovery"]) == np.array(recorded["mean_recovery"])
    return int(np.sum(rates & recoveries))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint")
    parser.add_argument("--old", metavar="REV", help="also with REV's kernel")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    got = fitness(args.checkpoint)
    if args.json:
        print(json.dumps(got))
        return
    state = json.loads(Path(args.checkpoint).read_text())["state"]
    recorded, n = state["fitness"], len(state["evaluated"])
    print(f"generation {state['generation'] - 1} of {args.checkpoint}: {n} rule sets")
    print(f"  this kernel: {same(recorded, got)}/{n} bit-identical to the recorded fitness")
    if args.old:
        old = run_json("benchmarks.recheck", [str(Path(args.checkpoint).resolve())], args.old)
        print(f"  {args.old}: {same(recorded, old)}/{n} bit-identical to the recorded fitness")


if __name__ == "__main__":
    main()
