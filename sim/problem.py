"""What the kernel runs, declared without it: the :class:`Problem` (model, learner, scenario)
and the lanes of a grid (SPEC §2, §4).

Lanes are rule set × terrain × start: over the T terrains of the scenario (``scenario.terrains``:
its terrain set, or its one step height) and the S starts of the grid, lane ``(g·T + t)·S + s``
is genome g on terrain t from start s (angle-major over the grid). :func:`lanes` gives them in
that order as a :class:`Lanes` table and :func:`sim.evaluate_lanes` takes them, so that a caller
may split the lanes into chunks (:func:`lane_range`) and put the outcomes together in order. A
kernel call holds at most :data:`LANES_PER_CALL` lanes; more are run in several calls.

Imports no kernel (no Numba): processes that only describe work — the client, the API, a job's
budget — use it as they are.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

from sim.params import Adapt, Body, Grid, Mode, Rules, Scenario

if TYPE_CHECKING:
    import numpy as np

#: The most lanes one kernel call holds (its inputs and outcome rows, about 100 bytes a lane).
LANES_PER_CALL = 1 << 16


class Lanes(NamedTuple):
    """A lane table, each column shape (m,): lane i runs genome ``genome_index[i]`` from
    (alpha0[i] deg, k0[i] N/m) on the terrain whose ground is at step_height[i] m from the
    scenario's ``step_time`` on."""

    genome_index: np.ndarray
    alpha0: np.ndarray
    k0: np.ndarray
    step_height: np.ndarray

    def part(self, which: slice) -> Lanes:
        """The lanes ``which`` of this table."""
        return Lanes(*(column[which] for column in self))


@dataclass(frozen=True)
class Problem:
    """What the kernel needs besides the lanes: the model, the learner and the scenario (whose
    terrains the lanes carry: each lane has its own step height)."""

    mode: Mode
    adapt: Adapt = Adapt.BOTH
    body: Body = field(default_factory=Body)
    rules: Rules = field(default_factory=Rules)
    scenario: Scenario = field(default_factory=Scenario)

    @property
    def max_steps_per_lane(self) -> int:
        """The most RK4 steps one lane can take: ``ceil(t_max / dt)`` per run, one run online,
        up to ``rules.max_episodes`` offline (flights are exact; falls and the shortcut take
        fewer)."""
        per_run = math.ceil(self.scenario.t_max / self.scenario.dt)
        return per_run * (self.rules.max_episodes if self.mode == Mode.OFFLINE else 1)


def make_problem(
    mode: Mode | str,
    *,
    scenario: Scenario | None = None,
    adapt: Adapt | str = Adapt.BOTH,
    body: Body | None = None,
    rules: Rules | None = None,
) -> Problem:
    """A :class:`Problem` from user-facing arguments (strings accepted for the enums)."""
    return Problem(
        mode=Mode(mode),
        adapt=Adapt(adapt),
        body=body or Body(),
        rules=rules or Rules(),
        scenario=scenario or Scenario(),
    )


def lane_count(n_genomes: int, grid: Grid, terrains: Sequence[float]) -> int:
    """How many lanes n genomes have over ``terrains`` × the grid's starts: n·T·S."""
    return n_genomes * len(terrains) * grid.size


def lanes(genomes: np.ndarray, grid: Grid, terrains: Sequence[float]) -> Lanes:
    """All n·T·S lanes of ``genomes`` over ``terrains`` (step heights, m; e.g. a scenario's
    ``terrains``) × the grid's starts, genome × terrain × start order."""
    return lane_range(len(genomes), grid, terrains, range(lane_count(len(genomes), grid, terrains)))


def lane_range(n_genomes: int, grid: Grid, terrains: Sequence[float], which: range) -> Lanes:
    """The lanes ``which`` (e.g. ``range(c, n, C)``) of the n_genomes·T·S lanes over
    ``terrains`` × the grid's starts (genome × terrain × start order), each column shape
    (len(which),), without the others."""
    import numpy as np

    total = lane_count(n_genomes, grid, terrains)
    index = np.arange(which.start, which.stop, which.step, dtype=np.int64)
    if index.size and not 0 <= index.min() <= index.max() < total:
        raise ValueError(f"lanes {which} outside 0..{total}")
    alpha, k = grid.starts()
    heights = np.array(terrains, dtype=np.float64)
    start = index % grid.size
    row = index // grid.size  # genome · T + terrain
    return Lanes(row // len(heights), alpha[start], k[start], heights[row % len(heights)])
