"""The public entry point: evaluate rule sets over the start grid (SPEC §2, §4).

    >>> from sim import evaluate, Grid, Scenario
    >>> ev = evaluate(genomes, mode="online", grid=Grid(), scenario=Scenario())
    >>> ev.success_rate, ev.mean_recovery          # shape (n_genomes,) each

The lanes — rule set × terrain × start, in the order of :func:`sim.problem.lanes` — run through
:func:`evaluate_lanes` in kernel calls of at most :data:`LANES_PER_CALL` lanes each; a caller may
split them into chunks (:func:`sim.problem.lane_range`) and put the outcomes together in order.
With one terrain (T = 1) lane ``g·S + s`` is genome g from start s, as without terrain sets.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from sim import genome as gn
from sim.kernel import Outcome, run_lanes
from sim.params import Adapt, Body, Grid, Mode, Rules, Scenario
from sim.problem import LANES_PER_CALL, Lanes, Problem, lanes, make_problem


@dataclass(frozen=True)
class Evaluation:
    """Results of n genomes over a grid of A angles × K stiffnesses, on T terrains.

    Per start, shape (n, A, K) on one terrain (a scenario without a terrain set) and
    (n, T, A, K) over a terrain set (``problem.scenario.step_heights``, in its order): success
    (bool); recovery (offline: failed episodes before the first surviving one, max_episodes on
    failure; online: s of the last parameter change, t_max on a fall); alpha (deg), k (N/m):
    final parameters; distance (m): x where the last run fell, or at t_max; episodes (offline
    episodes run). hops: stance phases integrated, in all.

    ``success_rate`` and ``mean_recovery`` (n,) are over all of a genome's terrain × start
    lanes; ``terrain_success_rate`` and ``terrain_mean_recovery`` (n, T) per terrain.
    """

    genomes: np.ndarray
    grid: Grid
    problem: Problem
    success: np.ndarray
    recovery: np.ndarray
    alpha: np.ndarray
    k: np.ndarray
    distance: np.ndarray
    episodes: np.ndarray
    hops: int

    @property
    def terrains(self) -> tuple[float, ...]:
        """The step heights (m) of the terrain axis, T values."""
        return self.problem.scenario.terrains

    @property
    def success_rate(self) -> np.ndarray:
        """Percentage of the terrain × start lanes that succeed, per genome, shape (n,)."""
        rate: np.ndarray = 100.0 * self.success.reshape(len(self.genomes), -1).mean(axis=1)
        return rate

    @property
    def mean_recovery(self) -> np.ndarray:
        """Recovery averaged over all terrain × start lanes (failures at the cap), per genome,
        shape (n,)."""
        recovery: np.ndarray = self.recovery.reshape(len(self.genomes), -1).mean(axis=1)
        return recovery

    @property
    def terrain_success_rate(self) -> np.ndarray:
        """Percentage of the starts that succeed, per genome and terrain, shape (n, T)."""
        shape = (len(self.genomes), len(self.terrains), -1)
        rate: np.ndarray = 100.0 * self.success.reshape(shape).mean(axis=2)
        return rate

    @property
    def terrain_mean_recovery(self) -> np.ndarray:
        """Recovery averaged over the starts, per genome and terrain, shape (n, T)."""
        shape = (len(self.genomes), len(self.terrains), -1)
        recovery: np.ndarray = self.recovery.reshape(shape).mean(axis=2)
        return recovery


def evaluate_lanes(
    genomes: np.ndarray, genome_index: np.ndarray, alpha0: np.ndarray, k0: np.ndarray,
    problem: Problem, *, step_height: np.ndarray | None = None, threads: int | None = None,
) -> Outcome:  # fmt: skip
    """Run explicit lanes: genome ``genomes[genome_index[i]]`` from (alpha0[i], k0[i]) on the
    terrain step_height[i] (m; None: every lane on the scenario's one step height, a terrain
    set must give them), in kernel calls of at most :data:`LANES_PER_CALL` lanes on
    ``threads`` threads (None: those in force, all cores by default; see :mod:`sim.jit`).

    Each lane's outcome depends only on its own inputs, so any split of the lanes into chunks
    and any number of threads give bit-identical results.
    """
    genes = gn.validate(genomes)
    if step_height is None:
        if problem.scenario.is_terrain_set:
            raise ValueError("lanes of a terrain set need their step_height")
        step_height = np.full(len(genome_index), problem.scenario.step_height)
    table = Lanes(genome_index, alpha0, k0, step_height)
    parts = []
    for i in range(0, max(1, len(genome_index)), LANES_PER_CALL):
        part = table.part(slice(i, i + LANES_PER_CALL))
        parts.append(
            run_lanes(
                genes, part.genome_index, part.alpha0, part.k0, part.step_height, problem, threads
            )
        )
    if len(parts) == 1:
        return parts[0]
    return Outcome(
        **{f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Outcome)}
    )


def evaluate(
    genomes: object | None = None,
    mode: Mode | str = Mode.ONLINE,
    *,
    grid: Grid | None = None,
    scenario: Scenario | None = None,
    adapt: Adapt | str = Adapt.BOTH,
    body: Body | None = None,
    rules: Rules | None = None,
) -> Evaluation:
    """Evaluate genomes (shape (n, 10) or (10,)) over the grid, on each of the scenario's
    terrains, in one set of kernel calls; ``None`` is the non-adapting model: adaptation
    switched off (``adapt="none"``).
    """
    grid = grid or Grid()
    if genomes is None:
        genomes, adapt = gn.BASELINE, Adapt.NONE
    genes = gn.validate(genomes)
    problem = make_problem(mode, scenario=scenario, adapt=adapt, body=body, rules=rules)
    table = lanes(genes, grid, problem.scenario.terrains)
    out = evaluate_lanes(
        genes, table.genome_index, table.alpha0, table.k0, problem, step_height=table.step_height
    )
    return assemble(genes, grid, problem, out)


def assemble(genes: np.ndarray, grid: Grid, problem: Problem, out: Outcome) -> Evaluation:
    """Shape the :class:`Outcome` of all n·T·S lanes (genome × terrain × start order, the
    terrains of ``problem.scenario``) into an :class:`Evaluation`."""
    sc = problem.scenario
    shape = (len(genes), *((len(sc.terrains),) if sc.is_terrain_set else ()), *grid.shape)
    return Evaluation(
        genomes=genes,
        grid=grid,
        problem=problem,
        success=out.success.reshape(shape),
        recovery=out.recovery.reshape(shape),
        alpha=out.alpha.reshape(shape),
        k=out.k.reshape(shape),
        distance=out.distance.reshape(shape),
        episodes=out.episodes.reshape(shape),
        hops=int(out.hops.sum()),
    )
