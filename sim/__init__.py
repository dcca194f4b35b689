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

Importing ``sim`` loads none of its modules: every name below is imported from its module when
first used (PEP 562, :func:`sim.lazy.lazy_names`). Its declarations (:mod:`sim.params`,
:mod:`sim.settings`, :mod:`sim.genome`, :mod:`sim.problem`) load no kernel; the names that run
it (:mod:`sim.evaluation`, :mod:`sim.jit`, :mod:`sim.kernel`, :mod:`sim.trajectory`) load Numba
(and take the compiled code from its cache). The declarations import
NumPy in the functions that compute with it (an axis's values, a genome's validation, the
lanes), so importing them loads no NumPy either. So the client, the CLI's ``--help`` and the
API stay light; the processes that evaluate load the kernel on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from sim.lazy import lazy_names

if TYPE_CHECKING:  # the names of the package (name as name), each imported when first used
    from sim import genome as genome
    from sim.evaluation import Evaluation as Evaluation
    from sim.evaluation import assemble as assemble
    from sim.evaluation import evaluate as evaluate
    from sim.evaluation import evaluate_lanes as evaluate_lanes
    from sim.jit import set_threads as set_threads
    from sim.jit import threads as threads
    from sim.kernel import Outcome as Outcome
    from sim.params import Adapt as Adapt
    from sim.params import Axis as Axis
    from sim.params import Body as Body
    from sim.params import Grid as Grid
    from sim.params import Mode as Mode
    from sim.params import Rules as Rules
    from sim.params import Scenario as Scenario
    from sim.problem import LANES_PER_CALL as LANES_PER_CALL
    from sim.problem import Lanes as Lanes
    from sim.problem import Problem as Problem
    from sim.problem import lane_count as lane_count
    from sim.problem import lane_range as lane_range
    from sim.problem import lanes as lanes
    from sim.problem import make_problem as make_problem
    from sim.trajectory import Trajectory as Trajectory
    from sim.trajectory import trace as trace
else:
    __getattr__, __dir__ = lazy_names(__name__)
