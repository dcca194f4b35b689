"""The reproduction's protocol: the GA runs (made by the executor,
:mod:`clients.reproduce.executors`: here with every run checkpointed in the runs folder, or on a
job service as one study), the choice of each mode's top three rule sets, then every analysis of
them (:mod:`clients.reproduce.experiments`) and the robustness experiment
(:mod:`clients.reproduce.robustness`).

A generation limit that runs out during the protocol's flat-ground runs stops it (nothing is
written); one that runs out during the robustness experiment's terrain-set runs leaves them
unfinished, and the report is written with those that are finished (and says so)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import sim
from clients.reproduce.evolution import evolution_part, top_rule_sets
from clients.reproduce.executors import Executor
from clients.reproduce.experiments import (
    MODES,
    Config,
    Timings,
    ablation_part,
    baseline_part,
    maps_part,
    run_specs,
    step_part,
    sweeps_part,
    trajectory_part,
)
from clients.reproduce.output import Output
from clients.reproduce.results import GARun
from clients.reproduce.robustness import robustness_part, rough_specs
from clients.reproduce.runs import Log, RunSpec, StoppedError


@dataclass(frozen=True)
class Run:
    """How a reproduction runs: where (``executor``), into which folders (``out``), its log."""

    executor: Executor
    out: Output
    log: Log


def _terrain_runs(specs: list[RunSpec], run: Run) -> tuple[list[GARun], str]:
    """The robustness experiment's runs up to the generation limit (the report is written
    without the rest), and what stopped them ('' when none did)."""
    runs = []
    for spec in specs:
        try:
            runs.extend(evolution_part([spec], run.executor, run.out, run.log))
        except StoppedError as stop:
            return runs, f"{stop} with {len(runs)} of {len(specs)} finished: run again to continue"
    return runs, ""


def run_experiments(config: Config, run: Run, timings: Timings) -> dict[str, Any]:
    """Every part of the module's table, timed; the parts by name (the fields of
    :class:`~clients.reproduce.results.Reproduction` from ``baseline`` to ``robustness``)."""
    out, log = run.out, run.log
    parts: dict[str, Any] = {}
    flat, rough = run_specs(config), rough_specs(config)
    with timings.part("evolution"):
        run.executor.start(flat + rough)
        parts["runs"] = evolution_part(flat, run.executor, out, log)
        terrain_runs, stopped = _terrain_runs(rough, run)
    parts["runs"] += terrain_runs
    parts["unfinished"] = [spec.name for spec in rough[len(terrain_runs) :]]
    top = {str(m): top_rule_sets(parts["runs"], m) for m in MODES}
    best = {mode: runs[0].best.genome for mode, runs in top.items()}
    online = best[str(sim.Mode.ONLINE)]
    with run.executor.analyses() as analyse:
        with timings.part("baseline"):
            parts["baseline"] = baseline_part(config, analyse, out)
        log(f"baseline: {parts['baseline'].success_rate:.2f}% of starts")
        with timings.part("maps"):
            parts["maps"] = maps_part(config, analyse, top, out)
        with timings.part("ablation"):
            parts["ablation"] = ablation_part(config, analyse, online, out)
        with timings.part("trajectories"):
            online_map = parts["maps"].of(sim.Mode.ONLINE)
            parts["trajectory"] = trajectory_part(config, analyse, online, online_map, out)
        with timings.part("step"):
            parts["step"] = step_part(config, analyse, best, out)
        with timings.part("step sweep"):
            parts["sweep"] = sweeps_part(config, analyse, top[str(sim.Mode.ONLINE)], out)
        if config.terrain is not None:
            with timings.part("robustness"):
                parts["robustness"] = robustness_part(config, analyse, parts["runs"], stopped, out)
        log("analyses done")
    return parts
