"""The reproduction's protocol: the GA runs (each checkpointed in the runs folder, finished
ones read back), the choice of each mode's top three rule sets, then every analysis of them
(:mod:`clients.reproduce.experiments`) and the robustness experiment
(:mod:`clients.reproduce.robustness`).

A generation limit that runs out during the protocol's flat-ground runs stops it (nothing is
written); one that runs out during the robustness experiment's terrain-set runs leaves them
unfinished, and the report is written with those that are finished (and says so)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import sim
from clients.reproduce.evolution import evolution_part, top_rule_sets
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
from clients.reproduce.runs import Limit, Log, RunsFolder, RunSpec, StoppedError
from worker.run import Workers, runner_for


@dataclass(frozen=True)
class Run:
    """How a reproduction runs: where (``workers``), into which folders (``out``), at most how
    many GA generations now (``limit``), whether run files are git-committed, and its log."""

    workers: Workers
    out: Output
    limit: Limit
    commit: bool
    log: Log


def _terrain_runs(
    specs: list[RunSpec], folder: RunsFolder, run: Run, log: Log
) -> tuple[list[GARun], str]:
    """The robustness experiment's runs up to the generation limit (the report is written
    without the rest), and what stopped them ('' when none did)."""
    runs = []
    for spec in specs:
        try:
            runs.extend(evolution_part([spec], folder, run.workers, run.limit, run.out, log))
        except StoppedError as stop:
            return runs, f"{stop} with {len(runs)} of {len(specs)} finished: run again to continue"
    return runs, ""


def run_experiments(config: Config, run: Run, timings: Timings) -> dict[str, Any]:
    """Every part of the module's table, timed; the parts by name (the fields of
    :class:`~clients.reproduce.results.Reproduction` from ``baseline`` to ``robustness``)."""
    out, log = run.out, run.log
    parts: dict[str, Any] = {}
    folder = RunsFolder(out.runs, commit=run.commit, log=log)
    rough = rough_specs(config)
    with timings.part("evolution"):
        parts["runs"] = evolution_part(run_specs(config), folder, run.workers, run.limit, out, log)
        terrain_runs, stopped = _terrain_runs(rough, folder, run, log)
    parts["runs"] += terrain_runs
    parts["unfinished"] = [spec.name for spec in rough[len(terrain_runs) :]]
    top = {str(m): top_rule_sets(parts["runs"], m) for m in MODES}
    best = {mode: runs[0].best.genome for mode, runs in top.items()}
    online = best[str(sim.Mode.ONLINE)]
    with runner_for(run.workers) as runner:
        with timings.part("baseline"):
            parts["baseline"] = baseline_part(config, runner, out)
        log(f"baseline: {parts['baseline'].success_rate:.2f}% of starts")
        with timings.part("maps"):
            parts["maps"] = maps_part(config, runner, top, out)
        with timings.part("ablation"):
            parts["ablation"] = ablation_part(config, runner, online, out)
        with timings.part("trajectories"):
            online_map = parts["maps"].of(sim.Mode.ONLINE)
            parts["trajectory"] = trajectory_part(config, runner, online, online_map, out)
        with timings.part("step"):
            parts["step"] = step_part(config, runner, best, out)
        with timings.part("step sweep"):
            parts["sweep"] = sweeps_part(config, runner, top[str(sim.Mode.ONLINE)], out)
        if config.terrain is not None:
            with timings.part("robustness"):
                parts["robustness"] = robustness_part(config, runner, parts["runs"], stopped, out)
        log("analyses done")
    return parts
