"""slipevo.sim: the compiled SLIP kernel, the offline and online learners and grid metrics.

Imports nothing from the other slipevo packages. Public API:

- :func:`evaluate` — rule sets × start grid → :class:`Evaluation` (per start and per rule set)
- :func:`evaluate_lanes` — explicit lanes → :class:`Outcome`; :func:`lanes`, :func:`lane_range`
  the genome × terrain × start lanes of a grid and terrains as a :class:`Lanes` table (all, or a
  range of them), :func:`lane_count`; :data:`LANES_PER_CALL`
- :func:`trace` — one lane's trajectory (apex events, α and k over time, body path)
- threads: :func:`threads`, :func:`set_threads` (all cores by default, see :mod:`sim.jit`)
- settings: :class:`Grid`, :class:`Axis`, :class:`Scenario`, :class:`Body`, :class:`Rules`,
  :class:`Mode`, :class:`Adapt`; :mod:`sim.settings` how each is declared once (type, unit,
  default, bounds and a request's limits)
- rule sets: :mod:`sim.genome` (validate, parse, render, the update Δp)
"""

from sim import genome
from sim.evaluate import (
    LANES_PER_CALL,
    Evaluation,
    Lanes,
    assemble,
    evaluate,
    evaluate_lanes,
    lane_count,
    lane_range,
    lanes,
    make_problem,
)
from sim.jit import set_threads, threads
from sim.kernel import Outcome, Problem
from sim.params import Adapt, Axis, Body, Grid, Mode, Rules, Scenario
from sim.trajectory import Trajectory, trace

__all__ = [
    "LANES_PER_CALL",
    "Adapt",
    "Axis",
    "Body",
    "Evaluation",
    "Grid",
    "Lanes",
    "Mode",
    "Outcome",
    "Problem",
    "Rules",
    "Scenario",
    "Trajectory",
    "assemble",
    "evaluate",
    "evaluate_lanes",
    "genome",
    "lane_count",
    "lane_range",
    "lanes",
    "make_problem",
    "set_threads",
    "threads",
    "trace",
]
