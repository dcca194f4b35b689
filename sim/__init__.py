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
  default, bounds and a request's limits); :class:`Problem`, :func:`make_problem`
- rule sets: :mod:`sim.genome` (validate, parse, render)

Importing ``sim`` (or any of its declarations: :mod:`sim.params`, :mod:`sim.settings`,
:mod:`sim.genome`, :mod:`sim.problem`) loads no kernel: the names that run it
(:data:`KERNEL_NAMES`) are imported from their modules when first used (PEP 562), and only
then is Numba loaded (and the compiled code taken from its cache). The declarations import
NumPy in the functions that compute with it (an axis's values, a genome's validation, the
lanes), so importing them loads no NumPy either. So the client, the CLI's ``--help`` and the
API stay light; the processes that evaluate load the kernel on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from sim import genome
from sim.lazy import lazy_names
from sim.params import Adapt, Axis, Body, Grid, Mode, Rules, Scenario
from sim.problem import (
    LANES_PER_CALL,
    Lanes,
    Problem,
    lane_count,
    lane_range,
    lanes,
    make_problem,
)

if TYPE_CHECKING:
    from sim.evaluation import Evaluation, assemble, evaluate, evaluate_lanes
    from sim.jit import set_threads, threads
    from sim.kernel import Outcome
    from sim.trajectory import Trajectory, trace

#: The names that load the kernel when first used: name -> the module that defines it.
KERNEL_NAMES = {
    "Evaluation": "sim.evaluation",
    "assemble": "sim.evaluation",
    "evaluate": "sim.evaluation",
    "evaluate_lanes": "sim.evaluation",
    "set_threads": "sim.jit",
    "threads": "sim.jit",
    "Outcome": "sim.kernel",
    "Trajectory": "sim.trajectory",
    "trace": "sim.trajectory",
}

if not TYPE_CHECKING:  # hidden from mypy, which would otherwise type every unknown name
    __getattr__, __dir__ = lazy_names(__name__, KERNEL_NAMES)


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
