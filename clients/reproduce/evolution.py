"""The GA runs of the protocol (made by an executor, :mod:`clients.reproduce.executors`) and the
paper's choice of rule sets from them: the top three per mode.

The paper reports the best rule set of each GA run (Table 1: the six offline runs) and studies
"the three most successful rule sets" (Fig. 10, 15, 16: online). :func:`top_rule_sets` does the
same for each mode over its runs on flat ground (3 seeds × 2 criteria): each run's best rule
set, the same genome found by several runs counted once, ordered by success rate (ties: lower
mean recovery, then the earlier run in the protocol's order), the first three kept.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

import sim
from clients.reproduce.executors import Executor
from clients.reproduce.output import Output
from clients.reproduce.results import GARun, RunGeneration
from clients.reproduce.runs import Log, RunOutcome, RunSpec
from worker import plots
from worker.fitness import Criterion
from worker.operators import rank

TOP = 3  # rule sets per mode, as the paper


def ga_run(spec: RunSpec, outcome: RunOutcome, out: Output) -> GARun:
    """The record of one finished GA run, with its fitness figure."""
    settings = spec.settings
    unit = settings.mode.recovery_unit
    history = [RunGeneration(**dict(s), recovery_unit=unit) for s in outcome.history]
    terrain = _terrain(spec)
    title = f"Evolution — {settings.mode}, criterion {settings.criterion}, seed {settings.seed}"
    title += "" if terrain is None else f", terrain {', '.join(f'{h:g}' for h in terrain)} m"
    png = plots.fitness_plot(history, criterion=settings.criterion, title=title, recovery_unit=unit)
    return GARun(
        name=spec.name,
        mode=settings.mode,
        criterion=settings.criterion,
        seed=settings.seed,
        terrain=terrain,
        wall_s=outcome.wall_s,
        timed_generations=outcome.timed_generations,
        generations_run=outcome.generations_run,
        best=outcome.best,
        history=history,
        figure=out.save(f"fitness_{spec.name}.png", png),
    )


def _terrain(spec: RunSpec) -> list[float] | None:
    """The run's terrain set (m), None on a single ground (flat or one step)."""
    heights = spec.settings.scenario.step_heights
    return None if heights is None else list(heights)


def evolution_part(
    specs: Sequence[RunSpec], executor: Executor, out: Output, log: Log
) -> list[GARun]:
    """Every GA run of ``specs`` (made by ``executor``), in order."""
    runs = []
    for spec in specs:
        run = ga_run(spec, executor.run(spec), out)
        what = "done now" if run.generations_run else "finished before"
        log(f"{spec.name}: {what}, best {run.best.success_rate:.2f}% {run.best.mean_recovery:.2f}")
        runs.append(run)
    return runs


def top_rule_sets(runs: Sequence[GARun], mode: sim.Mode | str, count: int = TOP) -> list[GARun]:
    """The runs of ``mode`` on flat ground whose best rule sets are the ``count`` most successful
    distinct ones (see the module docstring); each genome's first run in ``runs``' order."""
    mine, seen = [], set()
    for run in runs:
        if run.mode == mode and run.terrain is None and tuple(run.best.genome) not in seen:
            seen.add(tuple(run.best.genome))
            mine.append(run)
    if not mine:
        raise ValueError(f"no GA run of mode {mode}")
    success = np.array([run.best.success_rate for run in mine])
    recovery = np.array([run.best.mean_recovery for run in mine])
    order = rank(success, recovery, criterion=Criterion.SUCCESS_RATE)
    return [mine[int(i)] for i in order[:count]]


def found_by(runs: Sequence[GARun], genome: Sequence[float]) -> list[GARun]:
    """The runs whose best rule set is ``genome``."""
    return [run for run in runs if list(run.best.genome) == list(genome)]
