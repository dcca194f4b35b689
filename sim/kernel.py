"""The SLIP kernel: every lane (rule set × terrain × start) integrated on its own, compiled, on
all cores.

SPEC §1 (model), §3 (rules), §4 (learners) and §6 (shortcut). Each lane runs from its start to
its own end, so a set of lanes costs the sum of their own work and nothing more.

| part       | where                  | what                                                       |
|------------|------------------------|------------------------------------------------------------|
| stance     | :mod:`sim.stance`      | RK4 step of dt; the event inside a step (Hermite + Newton) |
| events     | :mod:`sim.lane`        | flights, apexes, learners, falls 1–4, t_max, the shortcut  |
| slots      | :func:`run_stream`     | one thread's lanes, ``SLOTS`` at a time                    |
| threads    | :func:`run_parallel`   | the lanes of a call over threads (``prange``)              |

A thread keeps ``SLOTS`` lanes in flight and steps all their stances together in one small
loop that LLVM vectorises (the RK4 step is a chain of four square roots and divisions; one lane
alone waits on it, eight in flight keep the units busy). When a lane's step crosses an event,
its event runs alone (:func:`sim.lane.advance`) and a lane that ends is replaced by the thread's
next one. Every lane's arithmetic is its own and in a fixed order (no fastmath, no fused
multiply-add; vector and scalar IEEE operations round alike), so results are bit-identical
whatever the number of threads, slots or lanes per call.

Times in s, positions in m, angles in degrees, stiffness in N/m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from sim import genome as gn
from sim import jit, stance
from sim import lane as ln
from sim.jit import njit
from sim.params import Adapt, Mode, Rules, Scenario
from sim.problem import Problem

SLOTS = 8  # lanes in flight per thread (measured: 8 beats 4 and 16, BENCHMARKS.md)
EVENT_COLUMNS = 8  # a recorded event: kind, t, x, y, vx, α, k, episode
PATH_COLUMNS = 4  # a recorded stance point: t, x, y, episode


@dataclass(frozen=True)
class Outcome:
    """Per-lane results, each shape (n_lanes,).

    success: survived (online) or found a surviving episode (offline); recovery: online the time
    (s) of the last apex that changed a parameter, t_max on a fall; offline the failed episodes
    before the first surviving one, max_episodes when none survived; alpha, k: the parameters at
    the end; distance: x (m) where the last run fell, or at t_max; episodes: episodes run (online
    1); hops: stance phases integrated (skipped strides not counted).
    """

    success: np.ndarray
    recovery: np.ndarray
    alpha: np.ndarray
    k: np.ndarray
    distance: np.ndarray
    episodes: np.ndarray
    hops: np.ndarray

    @classmethod
    def from_rows(cls, out: np.ndarray) -> Outcome:
        """From the kernel's (n, OUT_FIELDS) rows (:mod:`sim.lane`)."""
        return cls(
            success=out[:, ln.OUT_SUCCESS] != 0.0,
            recovery=out[:, ln.OUT_RECOVERY].copy(),
            alpha=out[:, ln.OUT_ALPHA].copy(),
            k=out[:, ln.OUT_K].copy(),
            distance=out[:, ln.OUT_DISTANCE].copy(),
            episodes=out[:, ln.OUT_EPISODES].astype(np.int64),
            hops=out[:, ln.OUT_HOPS].astype(np.int64),
        )


def pack_problem(problem: Problem) -> np.ndarray:
    """The problem as the kernel's float array (the indices of :mod:`sim.lane`)."""
    b, r, sc = problem.body, problem.rules, problem.scenario
    P = np.zeros(ln.PROBLEM_SIZE)
    P[ln.MASS], P[ln.L0], P[ln.GRAVITY] = b.mass, b.leg_length, b.gravity
    P[ln.DT], P[ln.T_MAX] = sc.dt, sc.t_max
    P[ln.STEP_TIME] = sc.step_time
    P[ln.THRESHOLD], P[ln.MAX_EPISODES] = r.threshold, r.max_episodes
    P[ln.SHORTCUT] = sc.shortcut
    P[ln.ONLINE] = problem.mode == Mode.ONLINE
    P[ln.ADAPTS] = problem.adapt != Adapt.NONE
    P[ln.START_HEIGHT], P[ln.START_SPEED] = b.start_height, b.start_speed
    P[ln.KE0] = 0.5 * b.mass * b.start_speed**2
    P[ln.GAIN_ANGLE], P[ln.GAIN_STIFFNESS] = r.gain_angle, r.gain_stiffness
    return P


def rule_table(genes: np.ndarray, rules: Rules, adapt: Adapt) -> np.ndarray:
    """SPEC §3 per genome, as the coefficients of Δp: shape (n, 2 branches, 2 parameters, 3).

    Branch 0 is the fall (r <= 0), 1 the rise (r > 0); parameter 0 is α (degrees), 1 is k
    (N/m). The three coefficients are (fixed, step, signed amount): Δp = step when fixed is 1,
    else signed amount · |r| · gain. A parameter that does not adapt gets a fixed step of 0.
    genes: (n, 10) validated rule sets.
    """
    table = np.zeros((genes.shape[0], 2, 2, 3))
    for p, (offset, fixed_step, adapts) in enumerate(
        ((gn.ANGLE, rules.fixed_step_angle, adapt.angle),
         (gn.STIFFNESS, rules.fixed_step_stiffness, adapt.stiffness))
    ):  # fmt: skip
        g = genes[:, offset : offset + 5]
        for rose in (0, 1):
            sign = np.where((g[:, 0] == 1.0) == bool(rose), 1.0, -1.0)
            fixed = g[:, 2 - rose] == 1.0  # gene 2: rise mode, gene 3: fall mode
            amount = g[:, 4 - rose]  # gene 4: rise amount, gene 5: fall amount
            table[:, rose, p, 0] = fixed | (not adapts)
            table[:, rose, p, 1] = sign * (amount * fixed_step) if adapts else 0.0
            table[:, rose, p, 2] = sign * amount
    return table


# ------------------------------------------------------------------------------- compiled part
@njit
def _park(S: np.ndarray, slot: int, l0: float, g: float) -> None:
    """An empty slot: at X = 0, Y = l0/2, at rest, with w = 0 and wl0 = g the spring force
    cancels gravity, so RK4 keeps it there and it raises no event."""
    S[:, slot] = 0.0
    S[ln.SY, slot], S[ln.SR2, slot] = l0 / 2, l0 * l0 / 4
    S[ln.SWL0, slot], S[ln.DEADLINE, slot] = g, math.inf


@njit
def _stance_event(
    slot: int, S: np.ndarray, lane: np.ndarray, table: np.ndarray, P: np.ndarray,
    out: np.ndarray, rec: np.ndarray, counts: np.ndarray,
) -> bool:  # fmt: skip
    """The last step of the lane in ``slot`` crossed liftoff, the ground or t_max: locate the
    event inside the step, reach it by a partial RK4 step, and advance the lane."""
    dt, t_max, g, l0 = P[ln.DT], P[ln.T_MAX], P[ln.GRAVITY], P[ln.L0]
    t_start = lane[ln.T_TD] + (S[ln.STEPS, slot] - 1.0) * dt
    a = S[ln.START_OF_STEP : ln.START_OF_STEP + ln.SR2 + 1, slot]
    theta, ground = stance.event_fraction(
        a[ln.SX], a[ln.SY], a[ln.SU], a[ln.SV], a[ln.SR2],
        S[ln.SX, slot], S[ln.SY, slot], S[ln.SU, slot], S[ln.SV, slot], S[ln.SR2, slot],
        l0 * l0, dt,
    )  # fmt: skip
    t_event = t_start + theta * dt
    happens = math.isfinite(theta) and t_event <= t_max
    if not happens:  # the run survives; its state is taken at t_max itself
        theta = min(max((t_max - t_start) / dt, 0.0), 1.0)
    X, Y, U, V = stance.rk4_partial(
        a[ln.SX], a[ln.SY], a[ln.SU], a[ln.SV], a[ln.SAX], a[ln.SAY],
        S[ln.SW, slot], S[ln.SWL0, slot], theta * dt, g,
    )  # fmt: skip
    x = lane[ln.FOOT] + X
    if not happens:
        kind, t = ln.SURVIVE, t_max
    else:
        kind, t = (ln.FALL if ground else ln.LIFTOFF), t_event
    return ln.advance(
        kind, t, x, lane[ln.GROUND] + Y, U, V, lane, table, P, S, slot, out, rec, counts
    )


@njit
def _record_path(path: np.ndarray, counts: np.ndarray, t: float, x: float, y: float,
                 episode: float) -> None:  # fmt: skip
    """Keep every ``stride``-th stance point in ``path`` (m, 4); when it is full, drop every
    other point and double the stride, so it holds evenly spaced points, at most m.
    counts: [events, points kept, stride, points seen]."""
    seen = counts[3]
    counts[3] = seen + 1
    if seen % counts[2] != 0:
        return
    if counts[1] == path.shape[0]:
        half = (counts[1] + 1) // 2
        for i in range(half):
            path[i] = path[2 * i]
        counts[1] = half
        counts[2] *= 2
        if seen % counts[2] != 0:
            return
    i = counts[1]
    path[i, 0], path[i, 1], path[i, 2], path[i, 3] = t, x, y, episode
    counts[1] = i + 1


@njit
def run_stream(
    queue: np.ndarray, genome_index: np.ndarray, alpha0: np.ndarray, k0: np.ndarray,
    step_height: np.ndarray, table: np.ndarray, P: np.ndarray, out: np.ndarray, rec: np.ndarray,
    path: np.ndarray, counts: np.ndarray,
) -> None:  # fmt: skip
    """Run lanes of the call, ``SLOTS`` at a time, taking each next one from the shared lane
    counter ``queue`` (int64 (1,), :func:`jit.take_next`) until none is left; write their rows
    of ``out`` (n, OUT_FIELDS). rec (m, 8), path (p, 4), counts (4,): the recorder
    (:func:`sim.lane.record_event`, :func:`_record_path`), shapes (0, 8) and (0, 4) when off."""
    g, l0sq = P[ln.GRAVITY], P[ln.L0] * P[ln.L0]
    h2, hh4, h, hh2, hh6, h6 = stance.step_constants(P[ln.DT])
    recording = path.shape[0] > 0
    S = np.zeros((ln.SLOT_ROWS, SLOTS))  # the slots (sim.lane), stance state stepped in place
    lanes = np.zeros((SLOTS, ln.LANE_FIELDS))
    busy = np.zeros(SLOTS, np.bool_)
    active = 0
    for s in range(SLOTS):
        busy[s] = _fill(s, queue, genome_index, alpha0, k0, step_height, lanes, table, P, S,
                        out, rec, counts)  # fmt: skip
        active += busy[s]
    T0 = ln.START_OF_STEP
    while active > 0:
        event = False
        for s in range(SLOTS):  # the hot loop: LLVM vectorises it across the slots
            X0, Y0, U0, V0 = S[ln.SX, s], S[ln.SY, s], S[ln.SU, s], S[ln.SV, s]
            AX0, AY0, R20 = S[ln.SAX, s], S[ln.SAY, s], S[ln.SR2, s]
            S[T0 + ln.SX, s], S[T0 + ln.SY, s], S[T0 + ln.SU, s], S[T0 + ln.SV, s] = X0, Y0, U0, V0
            S[T0 + ln.SAX, s], S[T0 + ln.SAY, s], S[T0 + ln.SR2, s] = AX0, AY0, R20
            X, Y, U, V, AX, AY, R2 = stance.rk4_step(
                X0, Y0, U0, V0, AX0, AY0, S[ln.SW, s], S[ln.SWL0, s], h2, hh4, h, hh2, hh6, h6, g
            )
            S[ln.SX, s], S[ln.SY, s], S[ln.SU, s], S[ln.SV, s] = X, Y, U, V
            S[ln.SAX, s], S[ln.SAY, s], S[ln.SR2, s] = AX, AY, R2
            steps = S[ln.STEPS, s] + 1.0
            S[ln.STEPS, s] = steps
            event |= (R2 >= l0sq) | (Y <= 0.0) | (steps >= S[ln.DEADLINE, s])  # noqa: SIM300
        if not (event or recording):
            continue
        for s in range(SLOTS):
            if not busy[s]:
                continue
            lane = lanes[s]
            if S[ln.SR2, s] >= l0sq or S[ln.SY, s] <= 0.0 or S[ln.STEPS, s] >= S[ln.DEADLINE, s]:
                if not _stance_event(s, S, lane, table, P, out, rec, counts):
                    busy[s] = _fill(s, queue, genome_index, alpha0, k0, step_height, lanes,
                                    table, P, S, out, rec, counts)  # fmt: skip
                    active -= not busy[s]
            elif recording:
                _record_path(
                    path, counts, lane[ln.T_TD] + S[ln.STEPS, s] * h, lane[ln.FOOT] + S[ln.SX, s],
                    lane[ln.GROUND] + S[ln.SY, s], lane[ln.FAILURES] + 1.0,
                )  # fmt: skip


@njit
def _fill(
    slot: int, queue: np.ndarray, genome_index: np.ndarray, alpha0: np.ndarray,
    k0: np.ndarray, step_height: np.ndarray, lanes: np.ndarray, table: np.ndarray,
    P: np.ndarray, S: np.ndarray, out: np.ndarray, rec: np.ndarray, counts: np.ndarray,
) -> bool:  # fmt: skip
    """Start lanes taken from ``queue`` in ``slot`` until one is in stance (True) or none is
    left (False, the slot parked)."""
    lane = lanes[slot]
    while True:
        i = jit.take_next(queue)
        if i >= genome_index.size:
            break
        lane[:] = 0.0
        lane[ln.LANE], lane[ln.GENOME] = i, genome_index[i]
        lane[ln.ALPHA], lane[ln.K], lane[ln.STEP_HEIGHT] = alpha0[i], k0[i], step_height[i]
        if ln.advance(ln.START, 0.0, 0.0, 0.0, 0.0, 0.0, lane, table, P, S, slot, out, rec,
                      counts):  # fmt: skip
            return True
    _park(S, slot, P[ln.L0], P[ln.GRAVITY])
    return False


@njit(parallel=True)
def run_parallel(
    streams: int, genome_index: np.ndarray, alpha0: np.ndarray, k0: np.ndarray,
    step_height: np.ndarray, table: np.ndarray, P: np.ndarray, out: np.ndarray,
) -> None:  # fmt: skip
    """All lanes of a call over ``streams`` threads, each taking the next lane not yet taken
    (so a thread that drew cheap lanes takes more: the threads finish together)."""
    queue = np.zeros(1, np.int64)
    for _ in numba.prange(streams):
        run_stream(queue, genome_index, alpha0, k0, step_height, table, P, out,
                   np.empty((0, EVENT_COLUMNS)), np.empty((0, PATH_COLUMNS)),
                   np.zeros(4, np.int64))  # fmt: skip


# ------------------------------------------------------------------------------- entry points
def run_lanes(
    genes: np.ndarray, genome_index: np.ndarray, alpha0: np.ndarray, k0: np.ndarray,
    step_height: np.ndarray, problem: Problem, threads: int | None = None,
) -> Outcome:  # fmt: skip
    """Run every lane to its end: lane i is rule set ``genes[genome_index[i]]`` from
    (alpha0[i] deg, k0[i] N/m) on the terrain of step_height[i] m (at the scenario's
    step_time). genes: (n, 10) validated; the others shape (m,).

    threads: how many threads (None: those in force, :func:`sim.jit.threads`).
    """
    index = np.ascontiguousarray(genome_index, dtype=np.int64)
    a0 = np.ascontiguousarray(alpha0, dtype=np.float64)
    k = np.ascontiguousarray(k0, dtype=np.float64)
    heights = np.ascontiguousarray(step_height, dtype=np.float64)
    if not index.size == a0.size == k.size == heights.size:
        raise ValueError("genome_index, alpha0, k0 and step_height must have the same length")
    table = rule_table(genes, problem.rules, problem.adapt)
    out = np.zeros((index.size, ln.OUT_FIELDS))
    with jit.LAUNCH_LOCK:
        previous = jit.threads()
        count = jit.set_threads(previous if threads is None else threads)
        try:
            run_parallel(max(1, min(count, index.size)), index, a0, k, heights, table,
                         pack_problem(problem), out)  # fmt: skip
        finally:
            jit.set_threads(previous)
    return Outcome.from_rows(out)


def rule_updates(
    genes: np.ndarray, r: np.ndarray, problem: Problem
) -> tuple[np.ndarray, np.ndarray]:
    """The update of SPEC §3 as the kernel applies it — its own rule code (:func:`rule_table`,
    :func:`sim.lane.apply_rules`) under ``problem``'s rules and adapt —: (Δα in degrees, Δk in
    N/m) of rule set ``genes[i]`` for the learning signal ``r[i]``, each shape (n,).

    genes: (n, 10) validated rule sets; r: shape (n,).
    """
    signals = np.ascontiguousarray(r, dtype=np.float64)
    if len(genes) != signals.size:
        raise ValueError("genes and r must have the same length")
    out = np.zeros((signals.size, 2))
    _rule_updates(rule_table(genes, problem.rules, problem.adapt), signals,
                  pack_problem(problem), out)  # fmt: skip
    return out[:, 0], out[:, 1]


@njit
def _rule_updates(table: np.ndarray, r: np.ndarray, P: np.ndarray, out: np.ndarray) -> None:
    """Row i of ``out`` (n, 2): what :func:`sim.lane.apply_rules` adds to α and k of a lane of
    rule set i (from α = k = 0) for signal r[i]."""
    lane = np.zeros(ln.LANE_FIELDS)
    for i in range(r.size):
        lane[:] = 0.0
        lane[ln.GENOME] = i
        ln.apply_rules(lane, r[i], table, P)
        out[i, 0], out[i, 1] = lane[ln.ALPHA], lane[ln.K]


def record_lane(
    genes: np.ndarray, alpha0: float, k0: float, problem: Problem, events: int, points: int
) -> tuple[Outcome, np.ndarray, np.ndarray, int]:
    """Run one lane (rule set ``genes`` (1, 10), on the scenario's one terrain: a terrain set is
    refused) and record it: (its outcome, its events (m, 8)
    — kind, t, x, y, vx, α, k, episode —, at most ``points`` evenly spaced stance points (p, 4)
    — t, x, y, episode — and the number of events that happened).

    ``events`` is the capacity for events; when more happened, the first ``events`` are
    returned and the count says so (the caller runs again with room for all).
    """
    rec = np.zeros((max(1, events), EVENT_COLUMNS))
    path = np.zeros((max(2, points), PATH_COLUMNS))
    counts = np.array([0, 0, 1, 0], dtype=np.int64)
    out = np.zeros((1, ln.OUT_FIELDS))
    run_stream(np.zeros(1, np.int64), np.zeros(1, np.int64), np.array([float(alpha0)]),
               np.array([float(k0)]), np.array([_one_terrain(problem.scenario)]),
               rule_table(genes, problem.rules, problem.adapt), pack_problem(problem), out, rec,
               path, counts)  # fmt: skip
    happened = int(counts[0])
    return Outcome.from_rows(out), rec[: min(happened, events)], path[: counts[1]], happened


def _one_terrain(scenario: Scenario) -> float:
    """The step height (m) of a scenario without a terrain set."""
    if scenario.is_terrain_set:
        raise ValueError("one lane runs on one terrain: give step_height, not step_heights")
    return scenario.step_height
