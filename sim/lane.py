"""One lane's events: flights, apexes, the learners and the ends of runs (SPEC §1, §3, §4, §6).

Scalar functions compiled by Numba. A lane is one rule set from one start on one terrain (its
step height); its bookkeeping is a row of floats (the fields below, counts stored exactly as
floats), its stance state a column of the slot arrays of :mod:`sim.kernel`. :func:`advance`
takes a lane from an event to its next stance (it writes the touchdown state and returns True)
or to its end (it writes the outcome and returns False):

| event     | what happens                                                                     |
|-----------|----------------------------------------------------------------------------------|
| start     | an episode starts at the start apex (x = 0, y = start height, vx = start speed)  |
| apex      | online learning (not at the start); falls 4 and 3 against the new α and k; the   |
|           | periodic-gait shortcut; exact ballistic descent to the touchdown height          |
|           | ground + l0·sin α (a touchdown after t_max: the run survives)                    |
| touchdown | foot fixed at x + l0·cos α; stance starts (RK4 in :mod:`sim.kernel`)             |
| liftoff   | fall 2 when vy <= 0 or vx <= 0; exact ballistic rise to the next apex            |
| fall      | the run ends; offline a failed episode updates (α, k) and the next one starts    |
| survive   | t_max reached: the run ends, successful                                          |

Units: s, m, m/s, degrees, N/m.
"""

from __future__ import annotations

import math

import numpy as np

from sim.jit import njit
from sim.stance import acceleration

# ---- event kinds (also the codes of recorded events, see sim.trajectory)
APEX, TOUCHDOWN, LIFTOFF, FALL, SURVIVE, START = 0, 1, 2, 3, 4, 5
EVENT_NAMES = ("apex", "touchdown", "liftoff", "fall", "survive")

PERIODIC_TOL = 1e-9  # SPEC §6: |Δy| (m) and |Δvx| (m/s) between consecutive apexes

# ---- the problem, one float array (sim.kernel.pack_problem); the step height is the lane's
MASS, L0, GRAVITY, DT, T_MAX, STEP_TIME = 0, 1, 2, 3, 4, 5
THRESHOLD, MAX_EPISODES, SHORTCUT, ONLINE, ADAPTS = 6, 7, 8, 9, 10
START_HEIGHT, START_SPEED, KE0, GAIN_ANGLE, GAIN_STIFFNESS = 11, 12, 13, 14, 15
PROBLEM_SIZE = 16

# ---- a lane's bookkeeping, one row of floats
LANE = 0  # index of the lane in the call's arrays
GENOME = 1  # row of the rule table
ALPHA, K = 2, 3  # deg, N/m: the parameters in force
FOOT, GROUND, T_TD = 4, 5, 6  # m, m, s: foot x, ground level and touchdown time of the stance
KE_PREV, LAST_CHANGE = 7, 8  # J, s: online, the previous apex's energy and the last change
FAILURES, D_PREV = 9, 10  # offline: failed episodes so far, distance of the last one (D_0 = 0)
PREV_T, PREV_X, PREV_Y, PREV_VX, PREV_GROUND, HAS_PREV = 11, 12, 13, 14, 15, 16  # last apex
HOPS = 17  # stance phases integrated
STEP_HEIGHT = 18  # m: the lane's terrain, the ground level seen by apexes at t >= step_time
LANE_FIELDS = 19

# ---- a lane's outcome, one row of floats (sim.kernel.Outcome)
OUT_SUCCESS, OUT_RECOVERY, OUT_ALPHA, OUT_K, OUT_DISTANCE, OUT_EPISODES, OUT_HOPS = range(7)
OUT_FIELDS = 7

# ---- a slot of sim.kernel.run_stream: one column of a (SLOT_ROWS, slots) array. One array for
# all that the stance loop touches lets LLVM prove its rows apart and vectorise the loop.
SX, SY, SU, SV, SAX, SAY, SR2 = range(7)  # the stance state (sim.stance), stepped in place
START_OF_STEP = 7  # rows 7-13: the same state at the start of the last step
SW, SWL0 = 14, 15  # spring constants of the stance: w = k/m (1/s²), wl0 = w·l0 (m/s²)
STEPS, DEADLINE = 16, 17  # RK4 steps since touchdown; the count at which t >= t_max (floats)
SLOT_ROWS = 18


@njit
def record_event(
    rec: np.ndarray, counts: np.ndarray, kind: int, t: float, x: float, y: float, vx: float,
    lane: np.ndarray,
) -> None:  # fmt: skip
    """Append (kind, t, x, y, vx, α, k, episode) to ``rec`` (n, 8) when it has room; counts[0]
    counts every event, so a caller can tell that ``rec`` was too small."""
    if rec.shape[0] == 0:
        return
    i = counts[0]
    counts[0] = i + 1
    if i < rec.shape[0]:
        rec[i, 0], rec[i, 1], rec[i, 2], rec[i, 3], rec[i, 4] = kind, t, x, y, vx
        rec[i, 5], rec[i, 6], rec[i, 7] = lane[ALPHA], lane[K], lane[FAILURES] + 1.0


@njit
def rule_delta(table: np.ndarray, genome: int, param: int, r: float, gain: float) -> float:
    """Δp of SPEC §3 for parameter ``param`` (0: α in degrees, 1: k in N/m) and signal r.

    table: (n_genomes, 2 branches, 2 parameters, 3) coefficients (fixed, step, signed
    amount) of :func:`sim.kernel.rule_table`; branch 1 is the rise (r > 0), 0 the fall.
    """
    branch = 1 if r > 0.0 else 0
    if table[genome, branch, param, 0] != 0.0:
        step: float = table[genome, branch, param, 1]
        return step
    amount: float = table[genome, branch, param, 2] * abs(r) * gain
    return amount


@njit
def apply_rules(lane: np.ndarray, r: float, table: np.ndarray, P: np.ndarray) -> bool:
    """Add the rule update for signal r to the lane's α and k; returns whether either moved."""
    genome = int(lane[GENOME])
    d_alpha = rule_delta(table, genome, 0, r, P[GAIN_ANGLE])
    d_k = rule_delta(table, genome, 1, r, P[GAIN_STIFFNESS])
    lane[ALPHA] += d_alpha
    lane[K] += d_k
    return d_alpha != 0.0 or d_k != 0.0


@njit
def apex_falls(alpha: float, k: float, height: float, l0: float) -> tuple[bool, float, float]:
    """Falls 4 and 3 at an apex ``height`` (m) over the ground: (fell, α in radians, l0·sin α)."""
    rad = alpha * (math.pi / 180.0)
    leg_height = l0 * math.sin(rad)
    fell = alpha <= 0.0 or alpha >= 90.0 or k <= 0.0 or height <= leg_height
    return fell, rad, leg_height


@njit
def skip_periodic(
    lane: np.ndarray, t: float, x: float, y: float, vx: float, ground: float, P: np.ndarray
) -> tuple[float, float]:
    """SPEC §6: on a repeating apex, skip whole strides up to the next terrain change or t_max.

    N strides of period T and length L, N chosen so that the apex stays strictly before the
    limit (the stride that reaches it is simulated). Returns the apex (t, x) after the skip.
    """
    if not (
        lane[HAS_PREV] != 0.0
        and lane[PREV_GROUND] == ground
        and abs(y - lane[PREV_Y]) <= PERIODIC_TOL
        and abs(vx - lane[PREV_VX]) <= PERIODIC_TOL
    ):
        return t, x
    period = t - lane[PREV_T]
    length = x - lane[PREV_X]
    before_step = t < P[STEP_TIME] and lane[STEP_HEIGHT] != 0.0
    limit = P[STEP_TIME] if before_step else P[T_MAX]
    strides = max(np.ceil((limit - t) / period) - 1.0, 0.0)
    return t + strides * period, x + strides * length


@njit
def finish(
    lane: np.ndarray, out: np.ndarray, success: bool, recovery: float, distance: float,
    episodes: float,
) -> None:  # fmt: skip
    """Write the lane's outcome row."""
    row = int(lane[LANE])
    out[row, OUT_SUCCESS] = 1.0 if success else 0.0
    out[row, OUT_RECOVERY] = recovery
    out[row, OUT_ALPHA] = lane[ALPHA]
    out[row, OUT_K] = lane[K]
    out[row, OUT_DISTANCE] = distance
    out[row, OUT_EPISODES] = episodes
    out[row, OUT_HOPS] = lane[HOPS]


@njit
def advance(
    kind: int, t: float, x: float, y: float, vx: float, vy: float,
    lane: np.ndarray, table: np.ndarray, P: np.ndarray, S: np.ndarray, slot: int,
    out: np.ndarray, rec: np.ndarray, counts: np.ndarray,
) -> bool:  # fmt: skip
    """Run the lane from an event (``kind`` at time t, position (x, y), velocity (vx, vy)) to its
    next touchdown or to its end.

    At a touchdown the stance state, spring constants, step count 0 and deadline go to column
    ``slot`` of S (SLOT_ROWS, n); returns True. At the end writes the lane's row of ``out``;
    returns False.
    ``rec``/``counts``: the event recorder (:func:`record_event`), shape (0, 8) when off.
    """
    mass, l0, g, t_max = P[MASS], P[L0], P[GRAVITY], P[T_MAX]
    online, shortcut = P[ONLINE] != 0.0, P[SHORTCUT] != 0.0
    while True:
        if kind == LIFTOFF:
            lane[HOPS] += 1.0
            record_event(rec, counts, LIFTOFF, t, x, y, vx, lane)
            if vy <= 0.0 or vx <= 0.0:  # fall 2
                kind = FALL
                continue
            rise = vy / g
            if t + rise > t_max:
                x, t, kind = x + vx * (t_max - t), t_max, SURVIVE
                continue
            t, x, y, kind = t + rise, x + vx * rise, y + 0.5 * g * rise * rise, APEX
        if kind in (START, APEX):
            start = kind == START
            if start:  # the start apex: falls 3 and 4 apply, online learning does not
                t, x, y, vx = 0.0, 0.0, P[START_HEIGHT], P[START_SPEED]
                lane[HAS_PREV] = 0.0
                lane[KE_PREV] = P[KE0]
            ground = lane[STEP_HEIGHT] if t >= P[STEP_TIME] else 0.0
            changed = False
            if online and not start:
                ke = 0.5 * mass * vx * vx
                r = (ke - lane[KE_PREV]) / lane[KE_PREV]
                lane[KE_PREV] = ke
                if abs(r) > P[THRESHOLD] and P[ADAPTS] != 0.0:
                    apply_rules(lane, r, table, P)
                    lane[LAST_CHANGE] = t
                    changed = True
            record_event(rec, counts, APEX, t, x, y, vx, lane)
            fell, rad, leg_height = apex_falls(lane[ALPHA], lane[K], y - ground, l0)
            if fell:
                kind = FALL
                continue
            if shortcut and not start and not changed:
                t, x = skip_periodic(lane, t, x, y, vx, ground, P)
            lane[PREV_T], lane[PREV_X], lane[PREV_Y] = t, x, y
            lane[PREV_VX], lane[PREV_GROUND], lane[HAS_PREV] = vx, ground, 1.0
            fall_time = math.sqrt(2.0 * (y - ground - leg_height) / g)
            t_td = t + fall_time
            if t_td > t_max:
                x, t, kind = x + vx * (t_max - t), t_max, SURVIVE
                continue
            X = -l0 * math.cos(rad)
            x_td = x + vx * fall_time
            lane[FOOT], lane[GROUND], lane[T_TD] = x_td - X, ground, t_td
            S[STEPS, slot] = 0.0
            S[DEADLINE, slot] = np.ceil((t_max - t_td) / P[DT])
            w = lane[K] / mass
            wl0 = w * l0
            S[SW, slot], S[SWL0, slot] = w, wl0
            V = -g * fall_time
            AX, AY, R2 = acceleration(X, leg_height, w, wl0, g)
            S[SX, slot], S[SY, slot], S[SU, slot], S[SV, slot] = X, leg_height, vx, V
            S[SAX, slot], S[SAY, slot], S[SR2, slot] = AX, AY, R2
            record_event(rec, counts, TOUCHDOWN, t_td, x_td, ground + leg_height, vx, lane)
            return True
        # kind is FALL or SURVIVE: the run ends at (t, x)
        survived = kind == SURVIVE
        record_event(rec, counts, kind, t, x, math.nan, math.nan, lane)
        if online:
            finish(lane, out, survived, lane[LAST_CHANGE] if survived else t_max, x, 1.0)
            return False
        if survived:
            finish(lane, out, True, lane[FAILURES], x, lane[FAILURES] + 1.0)
            return False
        # Offline (SPEC §4): learn from the distance of the failed episode, start the next.
        lane[FAILURES] += 1.0
        d_prev = lane[D_PREV]
        same = x == d_prev
        r = 0.0 if same else (1.0 if d_prev == 0.0 else (x - d_prev) / d_prev)
        lane[D_PREV] = x
        moved = apply_rules(lane, r, table, P)
        # An equal distance with no parameter change repeats until max_episodes: end at once.
        if lane[FAILURES] >= P[MAX_EPISODES] or (shortcut and same and not moved):
            finish(lane, out, False, P[MAX_EPISODES], x, P[MAX_EPISODES])
            return False
        kind = START
