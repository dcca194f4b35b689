"""slipevo.sim: the vectorized SLIP kernel, the offline and online learners and grid metrics.

Imports nothing from the other slipevo packages. Public API:

- :func:`evaluate` — rule sets × start grid → :class:`Evaluation` (per start and per rule set)
- :func:`trace` — one lane's trajectory (apex events, α and k over time, body path)
- settings: :class:`Grid`, :class:`Axis`, :class:`Scenario`, :class:`Body`, :class:`Rules`,
  :class:`Mode`, :class:`Adapt`
- rule sets: :mod:`sim.genome` (validate, parse, render, the update Δp)
"""

from sim import genome
from sim.evaluate import Evaluation, assemble, evaluate, evaluate_lanes, lanes, make_problem
from sim.kernel import Outcome, Problem
from sim.params import Adapt, Axis, Body, Grid, Mode, Rules, Scenario
from sim.trajectory import Trajectory, trace

__all__ = [
    "Adapt",
    "Axis",
    "Body",
    "Evaluation",
    "Grid",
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
    "lanes",
    "make_problem",
    "trace",
]
