"""The robustness experiment: do online rules evolved on a terrain set hold their flat-ground
success on a step down, as the paper's did (Fig. 16, SPEC §7), where rules evolved on flat
ground do not?

The flat-ground runs are the protocol's online ``success_rate`` runs; the terrain-set runs
(``online_success_rate_rough_sSEED``) evolve with the same settings but for the fitness
aggregated (``Config.aggregate``) over a step of each height of ``Config.terrain`` at
t_max / 2. The best rule set of each kind (by its own GA's fitness) is swept over the step
heights of the step sweep against the non-adapting model.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

import sim
from clients.reproduce.executors import Analyse
from clients.reproduce.experiments import Config, sweep_part
from clients.reproduce.output import Output
from clients.reproduce.results import GARun, Robustness, SweepPart
from clients.reproduce.runs import RunSpec, run_name
from worker import plots
from worker.fitness import Criterion
from worker.operators import rank
from worker.settings import EvolutionSettings

ONLINE, SUCCESS = sim.Mode.ONLINE, Criterion.SUCCESS_RATE


def rough_settings(config: Config, seed: int) -> EvolutionSettings:
    """The terrain-set run of ``seed``: the flat-ground online success_rate run's settings on
    ``config.terrain``, its fitness the ``config.aggregate`` over them."""
    assert config.terrain is not None
    flat = config.settings(ONLINE, SUCCESS, seed)
    scenario = replace(flat.scenario, step_heights=config.terrain)
    return replace(flat, scenario=scenario, aggregate=config.aggregate)


def rough_specs(config: Config) -> list[RunSpec]:
    """The terrain-set runs of the protocol (none without a robustness experiment)."""
    if config.terrain is None:
        return []
    return [
        RunSpec(run_name(ONLINE, SUCCESS, seed, rough=True), rough_settings(config, seed))
        for seed in config.seeds
    ]


def best_run(runs: Sequence[GARun]) -> GARun:
    """The run whose best rule set ranks first by its own GA's fitness (success rate, ties:
    lower mean recovery, then the earlier run)."""
    success = np.array([run.best.success_rate for run in runs])
    recovery = np.array([run.best.mean_recovery for run in runs])
    return runs[int(rank(success, recovery, criterion=SUCCESS)[0])]


def robustness_part(
    config: Config, analyse: Analyse, runs: Sequence[GARun], missing: str, out: Output
) -> Robustness:
    """The step sweeps of the best flat-ground and the best terrain-set online rule set, and
    both on one figure with the non-adapting model."""
    assert config.terrain is not None
    flat = [r for r in runs if r.mode == ONLINE and r.criterion == SUCCESS and r.terrain is None]
    rough = [r for r in runs if r.terrain is not None]
    flat_sweep = sweep_part(config, analyse, best_run(flat).best.genome, out,
                            "robustness_flat.png")  # fmt: skip
    labelled: list[tuple[str, SweepPart]] = [("evolved on flat ground", flat_sweep)]
    rough_sweep = None
    if rough:
        rough_sweep = sweep_part(config, analyse, best_run(rough).best.genome, out,
                                 "robustness_rough.png")  # fmt: skip
        labelled.append((f"evolved on {_heights(config.terrain)} m ({config.aggregate})",
                         rough_sweep))  # fmt: skip
    title = "Robustness — online rules evolved on flat ground vs on a terrain set"
    figure = out.save("robustness_step_sweep.png", plots.step_sweeps_plot(labelled, title))
    return Robustness(
        terrain=list(config.terrain), aggregate=config.aggregate,
        flat_runs=[r.name for r in flat], rough_runs=[r.name for r in rough],
        missing=missing, flat=flat_sweep, rough=rough_sweep, figure=figure,
    )  # fmt: skip


def _heights(heights: Sequence[float]) -> str:
    return "{" + ", ".join(f"{h:g}" for h in heights) + "}"
