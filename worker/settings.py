"""The settings of one evolution run (SPEC §5) and their JSON-ready form.

Each field of :class:`EvolutionSettings` is the one declaration of its setting (type, default,
unit, bounds and a request's limits, see :mod:`sim.settings`); the JSON round trip of every
settings dataclass goes through pydantic (:func:`to_json_dict`, :func:`from_json_dict`), which
reads the same declarations.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

import sim
from sim.settings import CONFIG, Interval, Setting, check, omit_defaults
from worker.fitness import Aggregate, Criterion

if TYPE_CHECKING:
    from pydantic import TypeAdapter

MIN_POPULATION = 4  # the smallest population for which every part of a generation is non-empty

T = TypeVar("T")


@dataclass(frozen=True)
class EvolutionSettings:
    """Everything that determines a run's results; the same settings give the same results.

    mode: when the rule sets learn (offline / online); criterion: what is optimised;
    generations: the number of populations evaluated (generation 0 is the random initial
    population, so the last one is ``generations - 1``); population: genomes per generation;
    seed: seeds ``numpy.random.default_rng`` (PCG64), the run's only source of randomness;
    grid, scenario, adapt, body, rules: passed to the simulation (SPEC §1–§4); aggregate: how
    the figures of a terrain set's terrains fold into the criterion (:class:`Aggregate`; one
    terrain: either gives its figures).
    """

    __pydantic_config__ = CONFIG

    mode: Annotated[
        sim.Mode,
        Setting("", "when the rules learn", help="When the rules learn: offline (between "
                "episodes) or online (at every apex)"),
    ] = sim.Mode.ONLINE  # fmt: skip
    criterion: Annotated[
        Criterion,
        Setting("", "what is optimised", help="success_rate (ties: lower mean recovery) or "
                "recovery_time (ties: higher success)"),
    ] = Criterion.SUCCESS_RATE  # fmt: skip
    generations: Annotated[
        int,
        Setting("", "populations to evaluate (generation 0 is the random one)", ge=0,
                limits=Interval(ge=1, le=1000)),
    ] = 100  # fmt: skip
    population: Annotated[
        int, Setting("", "genomes per generation", ge=MIN_POPULATION, limits=Interval(le=500))
    ] = 50
    seed: Annotated[
        int, Setting("", "seeds the run's only generator", ge=0, limits=Interval(le=2**63 - 1))
    ] = 0
    grid: Annotated[sim.Grid, Setting("", "the start grid (SPEC §2)")] = field(
        default_factory=sim.Grid
    )
    scenario: Annotated[sim.Scenario, Setting("", "the scenario (SPEC §1)")] = field(
        default_factory=sim.Scenario
    )
    adapt: Annotated[sim.Adapt, Setting("", "which parameters the rules change")] = sim.Adapt.BOTH
    body: Annotated[sim.Body, Setting("", "the hopper (SPEC §1)")] = field(default_factory=sim.Body)
    rules: Annotated[sim.Rules, Setting("", "the rule update's scales (SPEC §3, §4)")] = field(
        default_factory=sim.Rules
    )
    aggregate: Annotated[
        Aggregate,
        Setting("", "how a terrain set's per-terrain figures fold into the criterion: mean over "
                "all terrain × start lanes, or the worst terrain's", omit_default=True),
    ] = Aggregate.MEAN  # fmt: skip

    def __post_init__(self) -> None:
        object.__setattr__(self, "mode", sim.Mode(self.mode))
        object.__setattr__(self, "criterion", Criterion(self.criterion))
        object.__setattr__(self, "adapt", sim.Adapt(self.adapt))
        object.__setattr__(self, "aggregate", Aggregate(self.aggregate))
        check(self)

    def problem(self) -> sim.Problem:
        """The simulation problem of these settings."""
        return sim.make_problem(
            self.mode, scenario=self.scenario, adapt=self.adapt, body=self.body, rules=self.rules
        )

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (enums as their strings, nested settings as dicts)."""
        return to_json_dict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EvolutionSettings:
        """The inverse of :meth:`to_dict`; missing keys take their defaults."""
        return from_json_dict(cls, data)


_ADAPTERS: dict[type, TypeAdapter[Any]] = {}


def _adapter(cls: type[T]) -> TypeAdapter[T]:
    """The pydantic adapter of ``cls``, made on first use (pydantic's schema machinery is
    imported then: the CLI's options read the dataclasses alone)."""
    from pydantic import TypeAdapter

    if cls not in _ADAPTERS:
        _ADAPTERS[cls] = TypeAdapter(cls)
    return _ADAPTERS[cls]


def to_json_dict(value: object) -> dict[str, Any]:
    """A settings dataclass as a JSON-ready dict (enums as strings, tuples as lists; the
    ``omit_default`` settings left out at their defaults, :func:`sim.settings.omit_defaults`)."""
    data: dict[str, Any] = _adapter(type(value)).dump_python(value, mode="json")
    return omit_defaults(value, data)


def from_json_dict(cls: type[T], data: dict[str, Any]) -> T:
    """The settings dataclass ``cls`` from :func:`to_json_dict`'s form; missing keys take their
    defaults. Raises ``ValueError`` (pydantic's ``ValidationError``) for a bad value."""
    return _adapter(cls).validate_python(data)
