"""What every analysis kind shares: the spec of an analysis, the fields of every result, the
descriptor of a kind (:class:`Analysis`) and the helpers the kinds' runs use.

An analysis is an :class:`AnalysisSpec` (frozen; JSON round trip with :meth:`AnalysisSpec.to_dict`
and :meth:`AnalysisSpec.from_dict`). Every result has: ``kind``, ``mode``, ``genome`` (null: the
non-adapting model), ``rendering``, ``recovery_unit`` (:attr:`sim.Mode.recovery_unit`),
``recovery_cap`` (the recovery of a failed start: t_max or max_episodes), ``grid`` ({"angles":
[deg], "stiffness": [N/m]}), ``scenario`` (:class:`AnalysisResultBase`) and the kind's own
fields (its module's result model).

Grid evaluations go through a :class:`worker.runners.LaneRunner` (all batches of an analysis in
one run, so on Ray they share the cluster): :func:`evaluate`. Per-start arrays are nested lists
of shape A × K (row i = ``grid.angles[i]``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Generic, TypeVar, get_args

from pydantic import Field, SerializerFunctionWrapHandler, field_serializer

import sim
from sim import genome as gn
from sim.params import RecoveryUnit
from sim.settings import CONFIG, interval_text, omit_defaults, settings_of, within
from worker.analyses.kinds import AnalysisKind
from worker.results import Genes, Result
from worker.settings import from_json_dict, to_json_dict

if TYPE_CHECKING:
    import numpy as np

    from worker.runners import LaneRunner

NON_ADAPTING = gn.NON_ADAPTING
MAX_STEP_HEIGHTS = 40  # the most steps a step_sweep takes
MAX_STARTS = 12  # the most starts a trajectory takes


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
        for name, option in OPTIONS.items():  # each option is checked by the kind that takes it
            value = getattr(self, name)
            if option.kind == self.kind:
                option.check(value)
            elif value:
                raise ValueError(f"{name} is an option of {option.kind}, not of {self.kind}")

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


def check_step_heights(heights: tuple[float, ...]) -> None:
    """The option ``step_heights``: 1 to :data:`MAX_STEP_HEIGHTS` finite heights."""
    if not 1 <= len(heights) <= MAX_STEP_HEIGHTS:
        raise ValueError(f"step_sweep needs 1 to {MAX_STEP_HEIGHTS} step heights")
    if not all(math.isfinite(h) for h in heights):
        raise ValueError("step heights must be finite")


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


def check_starts(starts: tuple[tuple[float, float], ...]) -> None:
    """The option ``starts``: 1 to :data:`MAX_STARTS` starts within the grid's limits."""
    if not 1 <= len(starts) <= MAX_STARTS:
        raise ValueError(f"trajectory needs 1 to {MAX_STARTS} starts")
    for start in starts:
        _check_start(start)


@dataclass(frozen=True)
class Option:
    """An :class:`AnalysisSpec` field that only one kind takes: that kind's name, and the check
    of the value it is given (every other kind refuses a non-empty one)."""

    kind: str
    check: Callable[[Any], None]


#: The spec's options, declared beside its fields (a kind that takes a new option adds its field
#: and its entry here; the kind's module and the registry read them, so the spec imports neither).
OPTIONS: dict[str, Option] = {
    "step_heights": Option("step_sweep", check_step_heights),
    "starts": Option("trajectory", check_starts),
}


def analysed_scenario(scenario: sim.Scenario) -> sim.Scenario:
    """The scenario an evolution's rule set is analysed in by default: its own, or for a terrain
    set its first terrain."""
    return scenario.on_terrain(scenario.terrains[0])


class GridValues(Result):
    """The values of a start grid's two axes."""

    angles: list[float] = Field(description="start angles of attack, deg (A values)")
    stiffness: list[float] = Field(description="start leg stiffnesses, N/m (K values)")


class AnalysisResultBase(Result):
    """The fields of every analysis result: which analysis of which rule set, and how."""

    kind: str  # each kind's model narrows it to Literal["<its module's name>"]
    mode: sim.Mode
    genome: Genes | None = Field(description="the rule set's genes; null: the non-adapting model")
    rendering: str = Field(description="the rule set in words")
    recovery_unit: RecoveryUnit
    recovery_cap: float = Field(description="the recovery of a failed start: t_max or episodes")
    grid: GridValues
    scenario: sim.Scenario

    # No return annotation: pydantic then documents the scenario's fields (not "any").
    @field_serializer("scenario", mode="wrap")
    def _scenario(self, value: sim.Scenario, handler: SerializerFunctionWrapHandler):  # type: ignore[no-untyped-def]
        # the settings' own JSON form: no step_heights unless a terrain set (as before them)
        return omit_defaults(value, handler(value))


R = TypeVar("R", bound=AnalysisResultBase)


@dataclass(frozen=True)
class Analysis(Generic[R]):
    """One analysis kind: everything of it that is not shared by all (its module's
    ``ANALYSIS``, registered in :data:`worker.analyses.ANALYSES`).

    result: its result model (a member of the ``AnalysisResult`` union), whose ``kind`` is
    ``Literal["<the module's name>"]`` (:attr:`kind`). run: computes it with a lane runner.
    batches: the lanes of each runner batch the run makes, the kind's work budget
    (:func:`worker.budget.analysis_budget`). :attr:`options`: the :class:`AnalysisSpec` fields
    only this kind takes (:data:`OPTIONS`; the request's rules, :mod:`service.schemas.analyses`,
    follow). Its figure, if it has one, is
    drawn by :mod:`worker.plots` (:data:`worker.plots.figures.ANALYSIS_FIGURES`).
    """

    result: type[R]
    run: Callable[[AnalysisSpec, LaneRunner], R]
    batches: Callable[[AnalysisSpec], list[int]]

    @property
    def kind(self) -> AnalysisKind:
        """The kind: the value of its result's ``kind`` literal."""
        (value,) = get_args(self.result.model_fields["kind"].annotation)
        return AnalysisKind(value)

    @property
    def options(self) -> Mapping[str, Callable[[Any], None]]:
        """The spec options this kind takes (name → the check of its value)."""
        return {name: o.check for name, o in OPTIONS.items() if o.kind == self.kind}


def common_fields(spec: AnalysisSpec) -> dict[str, Any]:
    """The fields every result shares (:class:`AnalysisResultBase`)."""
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


def evaluate(
    runner: LaneRunner, grid: sim.Grid, runs: list[tuple[np.ndarray, sim.Problem]]
) -> list[sim.Evaluation]:
    """Evaluate (genes (n, 10), problem) pairs over ``grid`` in one runner call."""
    outcomes = runner.run([(genes, problem, grid) for genes, problem in runs])
    return [
        sim.assemble(genes, grid, problem, outcome)
        for (genes, problem), outcome in zip(runs, outcomes, strict=True)
    ]


def baseline(spec: AnalysisSpec, scenario: sim.Scenario | None = None) -> tuple[Any, Any]:
    """The (genes, problem) pair of the non-adapting model."""
    return gn.validate(gn.BASELINE), spec.problem(adapt=sim.Adapt.NONE, scenario=scenario)


def map_fields(evaluation: sim.Evaluation) -> dict[str, Any]:
    """Per-start success and recovery (A × K lists) and the two figures of one genome."""
    return {
        "success": evaluation.success[0].tolist(),
        "recovery": evaluation.recovery[0].tolist(),
        "success_rate": float(evaluation.success_rate[0]),
        "mean_recovery": float(evaluation.mean_recovery[0]),
    }
