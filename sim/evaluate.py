"""The public entry point: evaluate rule sets over the start grid (SPEC §2, §4).

    >>> from sim import evaluate, Grid, Scenario
    >>> ev = evaluate(genomes, mode="online", grid=Grid(), scenario=Scenario())
    >>> ev.success_rate, ev.mean_recovery          # shape (n_genomes,) each

Lanes are rule set × start. Lane ``g·S + s`` is genome g at start s (angle-major over the grid),
the order that :func:`lanes` gives and :func:`evaluate_lanes` takes, so that a caller may split
the lanes into chunks (:func:`lane_range`) and put the outcomes together in order. A kernel call
holds at most :data:`LANES_PER_CALL` lanes; more are run in several calls.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim import genome as gn
from sim.kernel import Outcome, Problem, run_lanes
from sim.params import Adapt, Body, Grid, Mode, Rules, Scenario

#: The most lanes one kernel call holds (its inputs and outcome rows, about 100 bytes a lane).
LANES_PER_CALL = 1 << 16


@dataclass(frozen=True)
class Evaluation:
    """Results of n genomes over a grid of A angles × K stiffnesses.

    Per start, shape (n, A, K): success (bool); recovery (offline: failed episodes before the
    first surviving one, max_episodes on failure; online: s of the last parameter change, t_max
    on a fall); alpha (deg), k (N/m): final parameters; distance (m): x where the last run fell,
    or at t_max; episodes (offline episodes run). hops: stance phases integrated, in all.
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
    def success_rate(self) -> np.ndarray:
        """Percentage of starts that succeed, per genome, shape (n,)."""
        rate: np.ndarray = 100.0 * self.success.reshape(len(self.genomes), -1).mean(axis=1)
        return rate

    @property
    def mean_recovery(self) -> np.ndarray:
        """Recovery averaged over all starts (failures at the cap), per genome, shape (n,)."""
        recovery: np.ndarray = self.recovery.reshape(len(self.genomes), -1).mean(axis=1)
        return recovery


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


def lanes(genomes: np.ndarray, grid: Grid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-lane (genome index, start angle, start stiffness), each shape (n·S,), genome-major."""
    return lane_range(len(genomes), grid, range(len(genomes) * grid.size))


def lane_range(
    n_genomes: int, grid: Grid, which: range
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(genome index, start angle, start stiffness) of lanes ``which`` (e.g. ``range(c, n, C)``)
    of the n_genomes·S genome-major lanes, each shape (len(which),), without the others."""
    index = np.arange(which.start, which.stop, which.step, dtype=np.int64)
    if index.size and not 0 <= index.min() <= index.max() < n_genomes * grid.size:
        raise ValueError(f"lanes {which} outside 0..{n_genomes * grid.size}")
    alpha, k = grid.starts()
    start = index % grid.size
    return index // grid.size, alpha[start], k[start]


def evaluate_lanes(
    genomes: np.ndarray, genome_index: np.ndarray, alpha0: np.ndarray, k0: np.ndarray,
    problem: Problem, *, threads: int | None = None,
) -> Outcome:  # fmt: skip
    """Run explicit lanes: genome ``genomes[genome_index[i]]`` from (alpha0[i], k0[i]), in
    kernel calls of at most :data:`LANES_PER_CALL` lanes on ``threads`` threads (None: those
    in force, all cores by default; see :mod:`sim.jit`).

    Each lane's outcome depends only on its own inputs, so any split of the lanes into chunks
    and any number of threads give bit-identical results.
    """
    genes = gn.validate(genomes)
    parts = []
    for i in range(0, max(1, len(genome_index)), LANES_PER_CALL):
        lanes = slice(i, i + LANES_PER_CALL)
        parts.append(
            run_lanes(genes, genome_index[lanes], alpha0[lanes], k0[lanes], problem, threads)
        )
    if len(parts) == 1:
        return parts[0]
    return Outcome(
        *(np.concatenate(f) for f in zip(*(vars(p).values() for p in parts), strict=True))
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
    """Evaluate genomes (shape (n, 10) or (10,)) over the grid; ``None`` is the non-adapting
    model: adaptation switched off (``adapt="none"``).
    """
    grid = grid or Grid()
    if genomes is None:
        genomes, adapt = gn.BASELINE, Adapt.NONE
    genes = gn.validate(genomes)
    problem = make_problem(mode, scenario=scenario, adapt=adapt, body=body, rules=rules)
    g_idx, alpha0, k0 = lanes(genes, grid)
    out = evaluate_lanes(genes, g_idx, alpha0, k0, problem)
    return assemble(genes, grid, problem, out)


def assemble(genes: np.ndarray, grid: Grid, problem: Problem, out: Outcome) -> Evaluation:
    """Shape a genome-major :class:`Outcome` of n·S lanes into an :class:`Evaluation`."""
    shape = (len(genes), *grid.shape)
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
