"""The reproduction's results as typed models: what ``results.json`` holds and the report reads.

Every part is the typed result of its analysis (:mod:`worker.analyses`) with the path of its
figure (``figure``, relative to the report); the claims are :class:`Claim` rows, each with a
stable :class:`ClaimId`.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Any

from pydantic import Field

import sim
from sim.params import RecoveryUnit
from worker.analyses import GridValues
from worker.analyses.ablation import AblationResult
from worker.analyses.stability_map import StabilityMapResult
from worker.analyses.step_sweep import StepSweepResult
from worker.analyses.trajectory import TrajectoryResult
from worker.fitness import Criterion
from worker.results import BestRuleSet, GenerationStats, Result


class ClaimId(StrEnum):
    """The stable id of each row of the report's table (the paper's finding it checks)."""

    BASELINE_SUCCESS_RATE = "baseline.success_rate"
    BASELINE_MEAN_RECOVERY = "baseline.mean_recovery"
    OFFLINE_GA_SUCCESS_RATE = "offline.ga.success_rate"
    OFFLINE_GA_RECOVERY_TIME = "offline.ga.recovery_time"
    OFFLINE_CRITERIA = "offline.criteria"
    OFFLINE_FAILURES = "offline.failures"
    OFFLINE_ANGLE_RULE = "offline.angle_rule"
    ONLINE_GA = "online.ga"
    ONLINE_WIDENING = "online.widening"
    ONLINE_ANGLE_RULE = "online.angle_rule"
    ABLATION_SUCCESS = "ablation.success"
    ABLATION_RECOVERY = "ablation.recovery"
    STEP_ONLINE = "step.online"
    STEP_OFFLINE = "step.offline"
    SWEEP_BASELINE_DOWN = "sweep.baseline_down"
    SWEEP_BASELINE_UP = "sweep.baseline_up"
    SWEEP_ONLINE_DOWN = "sweep.online_down"
    SWEEP_ONLINE_UP = "sweep.online_up"
    ROBUSTNESS = "robustness.terrain"
    TIMING_OFFLINE = "timing.offline"
    TIMING_ONLINE = "timing.online"

    @classmethod
    def offline_ga(cls, criterion: Criterion | str) -> ClaimId:
        """The offline GA row of ``criterion``."""
        return cls(f"offline.ga.{criterion}")

    @classmethod
    def timing(cls, mode: sim.Mode | str) -> ClaimId:
        """The wall-time row of ``mode``."""
        return cls(f"timing.{mode}")


class Verdict(StrEnum):
    """How slipevo's number compares with the paper's claim."""

    AGREES = "agrees"
    PARTLY = "partly"
    DIFFERS = "differs"
    NOT_APPLICABLE = "n/a"


class Claim(Result):
    """One row of the report's table."""

    id: ClaimId
    claim: str = Field(description="the paper's finding")
    paper: str = Field(description="the paper's number or statement")
    slipevo: str = Field(description="slipevo's number")
    verdict: Verdict
    where: str = Field(description="the figure or command")


class MapPart(StabilityMapResult):
    """A stability map with its figure."""

    figure: str


class PaperGrid(Result):
    """The non-adapting model on SPEC's 40 × 40 grid at 100 s."""

    success_rate: float
    mean_recovery: float
    grid: GridValues


class BaselinePart(MapPart):
    """The non-adapting map (offline units) and, when the grid is not SPEC's, its figures on
    SPEC's grid."""

    paper_grid: PaperGrid | None = None


class AblationPart(AblationResult):
    figure: str


class TrajectoryPart(TrajectoryResult):
    figure: str


class SweepPart(StepSweepResult):
    figure: str


class StepPart(Result):
    """The offline and online best facing the paper's step, and both figures stacked."""

    offline: TrajectoryPart
    online: TrajectoryPart
    figure: str

    def of(self, mode: sim.Mode | str) -> TrajectoryPart:
        return self.offline if sim.Mode(mode) == sim.Mode.OFFLINE else self.online


class Maps(Result):
    """The maps of each mode's top rule sets (best first,
    :func:`clients.reproduce.evolution.top_rule_sets`)."""

    offline: list[MapPart] = Field(min_length=1)
    online: list[MapPart] = Field(min_length=1)

    def top(self, mode: sim.Mode | str) -> list[MapPart]:
        """The top rule sets' maps of ``mode``, best first."""
        return self.offline if sim.Mode(mode) == sim.Mode.OFFLINE else self.online

    def of(self, mode: sim.Mode | str) -> MapPart:
        """The best rule set's map of ``mode``."""
        return self.top(mode)[0]


class Sweeps(Result):
    """The step sweep of each top online rule set (best first) and their figure together."""

    rule_sets: list[SweepPart] = Field(min_length=1)
    figure: str

    @property
    def best(self) -> SweepPart:
        return self.rule_sets[0]


class Robustness(Result):
    """Online rules evolved on flat ground against rules evolved on a terrain set.

    terrain: m, the step heights whose fitness the terrain-set runs aggregate (``aggregate``);
    flat_runs, rough_runs: the names of the finished runs of each kind; missing: why the
    terrain-set runs are not (all) there, empty when they are; flat, rough: the step sweep of
    the best rule set of each kind (rough is None without terrain-set runs); figure: both
    against the non-adapting model.
    """

    terrain: list[float]
    aggregate: str
    flat_runs: list[str]
    rough_runs: list[str]
    missing: str = ""
    flat: SweepPart
    rough: SweepPart | None = None
    figure: str


class RunGeneration(GenerationStats):
    """One generation of a GA run, with the unit of its recoveries."""

    recovery_unit: RecoveryUnit


class GARun(Result):
    """One GA run: its name in the runs folder, its best rule set and its generations.

    terrain: m, the step heights of a terrain-set run (None: flat ground); wall_s: the wall time
    the reproduction recorded over ``timed_generations`` of its generations (None when it was
    made elsewhere, e.g. by ``slipevo evolve``); generations_run: evaluated by this invocation
    (0 for a run finished before).
    """

    name: str
    mode: sim.Mode
    criterion: Criterion
    seed: int
    terrain: list[float] | None = None
    wall_s: float | None
    timed_generations: int = 0
    generations_run: int = 0
    best: BestRuleSet
    history: list[RunGeneration]
    figure: str


class Machine(Result):
    """Where the reproduction ran; the load average (1, 5, 15 min) when it started."""

    cores: int | None
    processor: str
    system: str
    python: str
    load_average: list[float]


class Reproduction(Result):
    """Everything a reproduction computed (``results.json``)."""

    setting: str
    config: dict[str, Any] = Field(description="clients.reproduce.experiments.Config.to_dict()")
    date: str
    machine: Machine
    workers: str
    command: str
    baseline: BaselinePart
    runs: list[GARun]
    maps: Maps
    ablation: AblationPart
    trajectory: TrajectoryPart
    step: StepPart
    sweep: Sweeps
    robustness: Robustness | None = None
    unfinished: list[str] = Field(
        default_factory=list, description="runs the generation limit left unfinished"
    )
    timings: dict[str, float] = Field(description="s per part, and the total")
    claims: list[Claim] = Field(default_factory=list)

    def claim(self, claim_id: ClaimId) -> Claim:
        """The row ``claim_id`` (KeyError when the reproduction has none)."""
        for row in self.claims:
            if row.id == claim_id:
                return row
        raise KeyError(claim_id)

    def runs_of(
        self, mode: sim.Mode | str, criterion: Criterion | str | None = None
    ) -> list[GARun]:
        """The runs of ``mode`` (and ``criterion``) on flat ground, in order."""
        return [
            run
            for run in self.runs
            if run.mode == mode
            and run.terrain is None
            and (criterion is None or run.criterion == criterion)
        ]
