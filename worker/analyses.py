"""Analyses of one rule set: the figures of the paper, computed by the kernel.

| kind            | paper figure       | what it computes                                          |
|-----------------|--------------------|-----------------------------------------------------------|
| ``stability_map`` | Fig. 2, 10       | per start: success, recovery, final α and k; the          |
|                 |                    | non-adapting model's success on the same grid (J curve)   |
| ``step_sweep``  | Fig. 15, 16        | success rate and mean recovery per step height, for the   |
|                 |                    | rule set and for the non-adapting model                   |
| ``ablation``    | Fig. 12            | the rule set with both halves, angle only, stiffness      |
|                 |                    | only and neither (``adapt`` both/angle/stiffness/none)    |
| ``trajectory``  | Fig. 9, 13, 14, 17 | α and k after every apex and the body path for chosen     |
|                 |                    | starts (offline: all episodes, one after the other)       |

An analysis is an :class:`AnalysisSpec` (frozen; JSON round trip with :meth:`AnalysisSpec.to_dict`
and :meth:`AnalysisSpec.from_dict`); :func:`run_analysis` runs it and returns its typed result
(:mod:`worker.results`).

Each kind is declared once, as an :class:`Analysis` in :data:`ANALYSES` (the one registry of the
analysis kinds): its result model, its run, its work budget (the lanes of its runner batches),
its figure and the spec options only it takes. The service makes one job kind of each
(:mod:`service.store.analyses`).

Grid evaluations go through a :class:`worker.runners.LaneRunner` (all batches of an analysis in
one run, so on Ray they share the cluster); trajectories are single lanes and run in-process with
:func:`sim.trace`, the runner's check (:meth:`worker.runners.LaneRunner.check`: a job's
cancellation) between them. Per-start arrays are nested lists of shape A × K (row i =
``grid.angles[i]``).

Every result has: ``kind``, ``mode``, ``genome`` (null: the non-adapting model), ``rendering``,
``recovery_unit`` (:attr:`sim.Mode.recovery_unit`), ``recovery_cap`` (the recovery of
a failed start: t_max or max_episodes), ``grid`` ({"angles": [deg], "stiffness": [N/m]}),
``scenario`` and the kind's own fields: one model per kind in :mod:`worker.results`
(:class:`~worker.results.StabilityMapResult` …).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Generic, TypeVar

import numpy as np

import sim
from sim import genome as gn
from sim.settings import CONFIG, interval_text, settings_of, within
from worker.results import (
    AblationResult,
    AblationVariant,
    AnalysisKind,
    AnalysisResult,
    AnalysisResultBase,
    GridValues,
    StabilityMapResult,
    StepSweepResult,
    TrajectoryResult,
    TrajectoryRun,
)
from worker.runners import LaneRunner
from worker.settings import from_json_dict, to_json_dict

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["ANALYSES", "Analysis", "AnalysisKind", "AnalysisResult", "AnalysisSpec", "run_analysis"]

MAX_STEP_HEIGHTS = 40
MAX_STARTS = 12
MAX_APEX_POINTS = 5_000  # per run: longer apex series are thinned evenly (ends kept)
MAX_PATH_POINTS = 2_000  # per run: the same for the body path
NON_ADAPTING = gn.NON_ADAPTING


@dataclass(frozen=True)
class AnalysisSpec:
    """One analysis of one rule set.

    genome: ten genes, or None for the non-adapting model. step_heights (m, negative = down):
    the steps of a ``step_sweep`` at ``scenario.step_time``. starts: (angle deg, stiffness N/m)
    of a ``trajectory``. grid: the start grid of the map-like kinds (for ``trajectory``, the
    grid of the non-adapting map its paths are drawn over). adapt, body, rules: the model the
    rule set runs in, as in :class:`worker.settings.EvolutionSettings` (an evolution's own for
    the map of its best rule set); the non-adapting model's adapt is always ``none``. The
    scenario has one terrain (an evolution over a terrain set is analysed on its first terrain,
    :func:`analysed_scenario`).
    """

    __pydantic_config__ = CONFIG

    kind: AnalysisKind
    mode: sim.Mode = sim.Mode.ONLINE
    genome: tuple[float, ...] | None = None
    grid: sim.Grid = field(default_factory=sim.Grid)
    scenario: sim.Scenario = field(default_factory=sim.Scenario)
    step_heights: tuple[float, ...] = ()
    starts: tuple[tuple[float, float], ...] = ()
    adapt: sim.Adapt = sim.Adapt.BOTH
    body: sim.Body = field(default_factory=sim.Body)
    rules: sim.Rules = field(default_factory=sim.Rules)

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", AnalysisKind(self.kind))
        object.__setattr__(self, "mode", sim.Mode(self.mode))
        object.__setattr__(self, "adapt", sim.Adapt.NONE if self.genome is None else self.adapt)
        object.__setattr__(self, "adapt", sim.Adapt(self.adapt))
        if self.genome is not None:
            genes = gn.validate(self.genome)
            if len(genes) != 1:
                raise gn.GenomeError("an analysis takes one genome")
            object.__setattr__(self, "genome", tuple(float(g) for g in genes[0]))
        heights = tuple(float(h) for h in self.step_heights)
        starts = tuple((float(a), float(k)) for a, k in self.starts)
        object.__setattr__(self, "step_heights", heights)
        object.__setattr__(self, "starts", starts)
        self._check_options()

    def _check_options(self) -> None:
        if self.scenario.is_terrain_set:
            raise ValueError(
                "an analysis runs on one terrain: give scenario.step_height, not "
                "scenario.step_heights (a step sweep takes its heights in step_heights)"
            )
        for owner in ANALYSES.values():  # each option is checked by the kind that takes it
            for option, check in owner.options.items():
                value = getattr(self, option)
                if owner.kind == self.kind:
                    check(value)
                elif value:
                    raise ValueError(f"{option} is an option of {owner.kind}, not of {self.kind}")

    @property
    def genes(self) -> np.ndarray:
        """The genome as shape (1, 10) (the baseline genome for the non-adapting model)."""
        return gn.validate(gn.BASELINE if self.genome is None else self.genome)

    def problem(
        self, *, adapt: sim.Adapt | None = None, scenario: sim.Scenario | None = None
    ) -> sim.Problem:
        """The simulation problem, optionally with another ``adapt`` or scenario."""
        return sim.make_problem(
            self.mode,
            scenario=scenario or self.scenario,
            adapt=adapt or self.adapt,
            body=self.body,
            rules=self.rules,
        )

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (enums as strings, tuples as lists)."""
        return to_json_dict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> AnalysisSpec:
        """The inverse of :meth:`to_dict`; missing keys take their defaults (a spec stored
        before adapt, body and rules were part of it: the defaults it ran with)."""
        return from_json_dict(cls, data)


def analysed_scenario(scenario: sim.Scenario) -> sim.Scenario:
    """The scenario an evolution's rule set is analysed in by default: its own, or for a terrain
    set its first terrain."""
    return scenario.on_terrain(scenario.terrains[0])


_SINGULAR = {"angles": "angle"}


def _check_start(start: tuple[float, float]) -> None:
    """A trajectory start within the limits of the grid's axes (:class:`sim.Grid`)."""
    for (name, (_, setting)), value in zip(settings_of(sim.Grid).items(), start, strict=True):
        bounds = setting.request
        if not within(value, bounds):
            raise ValueError(
                f"start ({start[0]}, {start[1]}): the {_SINGULAR.get(name, name)} must be "
                f"{interval_text(bounds)} {setting.unit}"
            )


def run_analysis(spec: AnalysisSpec, runner: LaneRunner) -> AnalysisResult:
    """Run ``spec``; its result (see the module docstring)."""
    result: AnalysisResult = ANALYSES[spec.kind].run(spec, runner)
    return result


def _common(spec: AnalysisSpec) -> dict[str, Any]:
    """The fields every result shares (:class:`worker.results.AnalysisResultBase`)."""
    offline = spec.mode == sim.Mode.OFFLINE
    problem = spec.problem()
    return {
        "kind": spec.kind,
        "mode": spec.mode,
        "genome": None if spec.genome is None else list(spec.genome),
        "rendering": NON_ADAPTING if spec.genome is None else gn.render(spec.genes[0]),
        "recovery_unit": spec.mode.recovery_unit,
        "recovery_cap": float(problem.rules.max_episodes if offline else spec.scenario.t_max),
        "grid": GridValues(
            angles=spec.grid.angles.values().tolist(),
            stiffness=spec.grid.stiffness.values().tolist(),
        ),
        "scenario": spec.scenario,
    }


def _evaluate(
    runner: LaneRunner, grid: sim.Grid, runs: list[tuple[np.ndarray, sim.Problem]]
) -> list[sim.Evaluation]:
    """Evaluate (genes (n, 10), problem) pairs over ``grid`` in one runner call."""
    outcomes = runner.run([(genes, problem, grid) for genes, problem in runs])
    return [
        sim.assemble(genes, grid, problem, outcome)
        for (genes, problem), outcome in zip(runs, outcomes, strict=True)
    ]


def _baseline(spec: AnalysisSpec, scenario: sim.Scenario | None = None) -> tuple[Any, Any]:
    """The (genes, problem) pair of the non-adapting model."""
    return gn.validate(gn.BASELINE), spec.problem(adapt=sim.Adapt.NONE, scenario=scenario)


def _map(evaluation: sim.Evaluation) -> dict[str, Any]:
    """Per-start success and recovery (A × K lists) and the two figures of one genome."""
    return {
        "success": evaluation.success[0].tolist(),
        "recovery": evaluation.recovery[0].tolist(),
        "success_rate": float(evaluation.success_rate[0]),
        "mean_recovery": float(evaluation.mean_recovery[0]),
    }


def _stability_map(spec: AnalysisSpec, runner: LaneRunner) -> StabilityMapResult:
    """The rule set's map and the non-adapting model's on the same grid."""
    runs = [(spec.genes, spec.problem())]
    if spec.genome is not None:
        runs.append(_baseline(spec))
    evaluations = _evaluate(runner, spec.grid, runs)
    rule, baseline = evaluations[0], evaluations[-1]
    base = _map(baseline)
    return StabilityMapResult(
        **_common(spec),
        **_map(rule),
        final_alpha=rule.alpha[0].tolist(),
        final_k=rule.k[0].tolist(),
        baseline_success=base["success"],
        baseline_success_rate=base["success_rate"],
        baseline_mean_recovery=base["mean_recovery"],
    )


def _step_sweep(spec: AnalysisSpec, runner: LaneRunner) -> StepSweepResult:
    """Per step height: the rule set's figures and the non-adapting model's."""
    scenarios = [replace(spec.scenario, step_height=h) for h in spec.step_heights]
    runs = []
    for scenario in scenarios:
        runs += [(spec.genes, spec.problem(scenario=scenario)), _baseline(spec, scenario)]
    evaluations = _evaluate(runner, spec.grid, runs)
    rule, baseline = evaluations[0::2], evaluations[1::2]
    return StepSweepResult(
        **_common(spec),
        step_heights=list(spec.step_heights),
        step_time=spec.scenario.step_time,
        success_rate=[float(e.success_rate[0]) for e in rule],
        mean_recovery=[float(e.mean_recovery[0]) for e in rule],
        baseline_success_rate=[float(e.success_rate[0]) for e in baseline],
        baseline_mean_recovery=[float(e.mean_recovery[0]) for e in baseline],
    )


ABLATION_VARIANTS = (sim.Adapt.BOTH, sim.Adapt.ANGLE, sim.Adapt.STIFFNESS, sim.Adapt.NONE)


def _ablation(spec: AnalysisSpec, runner: LaneRunner) -> AblationResult:
    """One variant per ``adapt`` of :data:`ABLATION_VARIANTS`; ``none`` is the non-adapting
    model."""
    runs = [(spec.genes, spec.problem(adapt=adapt)) for adapt in ABLATION_VARIANTS]
    evaluations = _evaluate(runner, spec.grid, runs)
    variants = [
        AblationVariant(adapt=adapt, **_map(evaluation))
        for adapt, evaluation in zip(ABLATION_VARIANTS, evaluations, strict=True)
    ]
    return AblationResult(**_common(spec), variants=variants)


def _trajectory(spec: AnalysisSpec, runner: LaneRunner) -> TrajectoryResult:
    """Per start, the traced run; the non-adapting model's success on ``grid`` on flat ground
    (the J curve the paths are drawn over)."""
    flat = replace(spec.scenario, step_height=0.0)
    (baseline,) = _evaluate(runner, spec.grid, [_baseline(spec, flat)])
    genome = None if spec.genome is None else spec.genes[0]
    runs = []
    for start in spec.starts:  # one lane each: the runner's check between them
        runner.check()
        runs.append(_trace(genome, start, spec))
    return TrajectoryResult(
        **_common(spec), runs=runs, baseline_success=baseline.success[0].tolist()
    )


def _trace(
    genome: np.ndarray | None, start: tuple[float, float], spec: AnalysisSpec
) -> TrajectoryRun:
    run = sim.trace(
        genome,
        start,
        spec.mode,
        scenario=spec.scenario,
        adapt=spec.adapt,
        body=spec.body,
        rules=spec.rules,
    )
    apex = _thin(len(run.apex_t), MAX_APEX_POINTS)
    path = _thin(len(run.path_t), MAX_PATH_POINTS)
    return TrajectoryRun(
        start=start,
        apex_t=run.apex_t[apex].tolist(),
        alpha=run.alpha[apex].tolist(),
        k=run.k[apex].tolist(),
        episode=run.episode[apex].tolist(),
        path_t=run.path_t[path].tolist(),
        path_x=run.path_x[path].tolist(),
        path_y=run.path_y[path].tolist(),
        path_episode=run.path_episode[path].tolist(),
        thinned=bool(len(apex) < len(run.apex_t) or len(path) < len(run.path_t)),
        success=run.success,
        recovery=run.recovery,
        final_alpha=run.final_alpha,
        final_k=run.final_k,
        distance=run.distance,
    )


def _thin(n: int, most: int) -> np.ndarray:
    """Indices of at most ``most`` of n points, evenly spread, both ends kept."""
    if n <= most:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, most).round().astype(int))


def _check_step_heights(heights: tuple[float, ...]) -> None:
    if not 1 <= len(heights) <= MAX_STEP_HEIGHTS:
        raise ValueError(f"step_sweep needs 1 to {MAX_STEP_HEIGHTS} step heights")
    if not all(np.isfinite(heights)):
        raise ValueError("step heights must be finite")


def _check_starts(starts: tuple[tuple[float, float], ...]) -> None:
    if not 1 <= len(starts) <= MAX_STARTS:
        raise ValueError(f"trajectory needs 1 to {MAX_STARTS} starts")
    for start in starts:
        _check_start(start)


def map_batches(grid: sim.Grid, adapting: bool) -> list[int]:
    """The runner batches of a stability map: the rule set over the grid and, for an adapting
    one, the non-adapting model over the same grid (lanes per batch)."""
    return [grid.size, grid.size] if adapting else [grid.size]


# The batches of each kind's run (lanes per runner batch; worker.budget turns them into its
# budget) and its figure (worker.plots; Matplotlib is imported only when a figure is drawn).


def _stability_map_batches(spec: AnalysisSpec) -> list[int]:
    return map_batches(spec.grid, spec.genome is not None)


def _step_sweep_batches(spec: AnalysisSpec) -> list[int]:
    return [spec.grid.size] * (2 * len(spec.step_heights))


def _ablation_batches(spec: AnalysisSpec) -> list[int]:
    return [spec.grid.size] * len(ABLATION_VARIANTS)


#: The most runs a trajectory start costs: :func:`sim.trace` runs its lane again, with room
#: for every event, when the first run had more events than it guessed.
TRACE_RUNS = 2


def _trajectory_batches(spec: AnalysisSpec) -> list[int]:
    return [spec.grid.size] + [1] * (TRACE_RUNS * len(spec.starts))


def _stability_map_figure(result: StabilityMapResult) -> Figure:
    from worker.plots.maps import stability_map_figure

    return stability_map_figure(result)


def _step_sweep_figure(result: StepSweepResult) -> Figure:
    from worker.plots.curves import step_sweep_figure

    return step_sweep_figure(result)


def _ablation_figure(result: AblationResult) -> Figure:
    from worker.plots.maps import ablation_figure

    return ablation_figure(result)


def _trajectory_figure(result: TrajectoryResult) -> Figure:
    from worker.plots.trajectories import trajectory_figure

    return trajectory_figure(result)


R = TypeVar("R", bound=AnalysisResultBase)


@dataclass(frozen=True)
class Analysis(Generic[R]):
    """One analysis kind: everything of it that is not shared by all (a row of
    :data:`ANALYSES`).

    result: its result model (:mod:`worker.results`, a member of its ``AnalysisResult``
    union). run: computes it with a lane runner. batches: the lanes of each runner batch the run
    makes, the kind's work budget (:func:`worker.budget.analysis_budget`). figure: draws a
    result (:mod:`worker.plots`). options: the :class:`AnalysisSpec` fields only this kind takes,
    each with the check of its value (every other kind refuses a non-empty one).
    """

    kind: AnalysisKind
    result: type[R]
    run: Callable[[AnalysisSpec, LaneRunner], R]
    batches: Callable[[AnalysisSpec], list[int]]
    figure: Callable[[R], Figure]
    options: Mapping[str, Callable[[Any], None]] = field(default_factory=dict)


#: Every analysis kind, declared once: the one registry the runs, budgets, figures, the spec's
#: options and the service's job kinds read (one entry per :class:`AnalysisKind`, in its order).
ANALYSES: dict[AnalysisKind, Analysis[Any]] = {
    analysis.kind: analysis
    for analysis in (
        Analysis(
            AnalysisKind.STABILITY_MAP,
            result=StabilityMapResult,
            run=_stability_map,
            batches=_stability_map_batches,
            figure=_stability_map_figure,
        ),
        Analysis(
            AnalysisKind.STEP_SWEEP,
            result=StepSweepResult,
            run=_step_sweep,
            batches=_step_sweep_batches,
            figure=_step_sweep_figure,
            options={"step_heights": _check_step_heights},
        ),
        Analysis(
            AnalysisKind.ABLATION,
            result=AblationResult,
            run=_ablation,
            batches=_ablation_batches,
            figure=_ablation_figure,
        ),
        Analysis(
            AnalysisKind.TRAJECTORY,
            result=TrajectoryResult,
            run=_trajectory,
            batches=_trajectory_batches,
            figure=_trajectory_figure,
            options={"starts": _check_starts},
        ),
    )
}
