"""A plain-Python scalar reference of the SLIP model and its learners (SPEC §1, §3, §4).

This is a *test oracle*: it is written from docs/MODEL.md alone, independently of the kernel
in ``sim/``, and favours readability over speed. It runs one lane (one rule set from one start)
at a time, with Python floats only. It has no periodic-gait shortcut (SPEC §6).

Model (SPEC §1)
    * Flight is ballistic and solved in closed form.
    * Touchdown happens while descending, when the height over the ground equals ``l0·sin α``; the
      foot is then fixed at ``x + l0·cos α`` on the ground.
    * Stance integrates the 4-state system (x, y, vx, vy) with classic RK4 at a fixed step ``dt``,
      timed from touchdown. A stance event (liftoff: the leg length is back to l0; fall 1: y reaches
      the ground) is detected at the end of a step and located inside it by bisection on the length
      ``h`` of a partial RK4 step from the last full step's state.
    * Falls: 1. y <= ground during stance; 2. at liftoff vy <= 0 or vx <= 0; at an apex (the start
      included), after any online update: 4. α not in (0°, 90°) or k <= 0, then 3. height over the
      ground <= l0·sin α.
    * Terrain: each flight (and the stance that follows it) sees the ground in force at the flight's
      apex time: ``step_height`` when ``t_apex >= step_time``, else 0.
    * ``t_max``: any event later than ``t_max`` does not happen; the run survives, and its distance
      is x at ``t_max`` (exact in flight; a partial RK4 step in stance).

Learners (SPEC §3, §4)
    * Offline: episodes from the start state with the current (α, k); after a failed episode n the
      rule update uses r from the distances D_n, D_{n-1} (D_0 = 0). Recovery is the number of failed
      episodes before the first surviving one, ``max_episodes`` when none survives.
    * Online: at every apex after the start, r = (KE_n - KE_{n-1}) / KE_{n-1}, with KE = ½ m vx²;
      the parameters change only when |r| > threshold. Recovery is the time of the last apex that
      changed a parameter (0 when none), ``t_max`` when the run fell.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import partial

from sim.params import Body, Rules, Scenario

State = tuple[float, float, float, float]  # x, y, vx, vy

#: Bisection iterations when locating a stance event inside one RK4 step: dt·2⁻⁴⁴ ≈ 6e-17 s,
#: below the resolution of a double at t ~ 1 s.
BISECTION_STEPS = 44


# --------------------------------------------------------------------------------------------
# The rule update (SPEC §3)
# --------------------------------------------------------------------------------------------


def parameter_delta(genes: Sequence[float], r: float, fixed_step: float, gain: float) -> float:
    """Δp for one parameter from its five genes (direction, rise mode, fall mode, rise amount,
    fall amount) and the relative change ``r`` of the learning signal.

    r > 0 takes the rise branch, anything else the fall branch (r = 0 is offline's "fallen with
    size zero": a Fixed step applies, an Unfixed step is zero).
    """
    increase = genes[0] == 1.0
    rose = r > 0
    sign = 1.0 if increase == rose else -1.0
    fixed = (genes[1] if rose else genes[2]) == 1.0
    amount = genes[3] if rose else genes[4]
    size = amount * fixed_step if fixed else amount * abs(r) * gain
    return sign * size


def update(
    genome: Sequence[float], r: float, alpha: float, k: float, adapt: str, rules: Rules
) -> tuple[float, float]:
    """The new (α, k) after a rule update with signal ``r``; only the adapted parameters move."""
    if adapt in ("both", "angle"):
        alpha = alpha + parameter_delta(genome[0:5], r, rules.fixed_step_angle, rules.gain_angle)
    if adapt in ("both", "stiffness"):
        k = k + parameter_delta(genome[5:10], r, rules.fixed_step_stiffness, rules.gain_stiffness)
    return alpha, k


# --------------------------------------------------------------------------------------------
# Stance: RK4 on the 4-state system (SPEC §1)
# --------------------------------------------------------------------------------------------


def derivative(s: State, k: float, foot_x: float, ground: float, body: Body) -> State:
    """(ẋ, ẏ, ẍ, ÿ) in stance: ẍ = (k/m)(l0/l − 1)(x − x_f), ÿ = (k/m)(l0/l − 1)(y − g_y) − g."""
    x, y, vx, vy = s
    dx = x - foot_x
    dy = y - ground
    length = math.sqrt(dx * dx + dy * dy)
    c = (k / body.mass) * (body.leg_length / length - 1.0)
    return (vx, vy, c * dx, c * dy - body.gravity)


def rk4_step(s: State, h: float, k: float, foot_x: float, ground: float, body: Body) -> State:
    """One classic RK4 step of length ``h`` from state ``s``."""

    def shifted(base: State, d: State, f: float) -> State:
        return (base[0] + f * d[0], base[1] + f * d[1], base[2] + f * d[2], base[3] + f * d[3])

    k1 = derivative(s, k, foot_x, ground, body)
    k2 = derivative(shifted(s, k1, h / 2), k, foot_x, ground, body)
    k3 = derivative(shifted(s, k2, h / 2), k, foot_x, ground, body)
    k4 = derivative(shifted(s, k3, h), k, foot_x, ground, body)
    return (
        s[0] + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
        s[1] + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
        s[2] + h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]),
        s[3] + h / 6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3]),
    )


def locate(step: Callable[[float], State], happened: Callable[[State], bool], dt: float) -> float:
    """The partial step length h in (0, dt] at which ``happened`` turns true, by bisection.

    ``step(h)`` is the state after a partial RK4 step of length h from the last full step;
    ``happened`` is false at h = 0 and true at h = dt.
    """
    lo, hi = 0.0, dt
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        if happened(step(mid)):
            hi = mid
        else:
            lo = mid
    return hi


# --------------------------------------------------------------------------------------------
# One run
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Run:
    """The result of one run (one episode).

    fell: the run fell by ``t_max``; distance: x where it fell, or at ``t_max``; alpha, k: the
    parameters at the end (online: after the last update); recovery: online only, the time of the
    last apex that changed a parameter (0 when none); apexes: apexes reached after the start;
    cause: how the run ended; vx: the horizontal velocity at the end; shortest_stance: the
    shortest stance phase completed (s, ``inf`` when none).
    """

    fell: bool
    distance: float
    alpha: float
    k: float
    recovery: float
    apexes: int
    cause: str  # "flight" or "stance" (survived, in that phase at t_max); else the fall:
    # "ground" (1), "liftoff" (2), "height" (3), "range" (4)
    vx: float
    shortest_stance: float


def ground_at(t_apex: float, scenario: Scenario) -> float:
    """The ground level of the flight whose apex is at ``t_apex`` (SPEC §1, terrain)."""
    return scenario.step_height if t_apex >= scenario.step_time else 0.0


def stance(
    s: State, t_td: float, k: float, foot_x: float, ground: float, body: Body, scenario: Scenario
) -> tuple[str, float, State]:
    """Integrate one stance phase from touchdown state ``s`` at time ``t_td``.

    Returns (kind, t, state): kind "liftoff" (the leg is back to l0), "ground" (fall 1: y reached
    the ground) or "timeout" (``t_max`` came first; the state is then the one at ``t_max``).
    Steps are of length ``dt`` timed from touchdown; an event is detected at the end of a step
    and located inside it by bisection on a partial RK4 step from the start of that step.
    """
    l0, dt, t_max = body.leg_length, scenario.dt, scenario.t_max

    def step(h: float, base: State) -> State:
        return rk4_step(base, h, k, foot_x, ground, body)

    def lifted(q: State) -> bool:
        return math.hypot(q[0] - foot_x, q[1] - ground) >= l0

    def grounded(q: State) -> bool:
        return q[1] <= ground

    i = 0
    while True:
        t_i = t_td + i * dt  # the start of step i
        new = step(dt, s)
        events: list[tuple[float, str]] = []
        for kind, happened in (("liftoff", lifted), ("ground", grounded)):
            if happened(new):
                events.append((locate(partial(step, base=s), happened, dt), kind))
        if events:
            h, kind = min(events)
            if t_i + h > t_max:
                return "timeout", t_max, step(t_max - t_i, s)
            return kind, t_i + h, step(h, s)
        if t_i + dt >= t_max:
            return "timeout", t_max, step(t_max - t_i, s)
        s = new
        i += 1


def run(
    alpha: float,
    k: float,
    *,
    genome: Sequence[float] | None = None,
    online: bool = False,
    adapt: str = "both",
    body: Body | None = None,
    rules: Rules | None = None,
    scenario: Scenario | None = None,
    log: list[tuple[str, float, State]] | None = None,
) -> Run:
    """One run from the start apex with parameters (α, k); online learning when ``online``.

    ``log``, when given, receives every event as (kind, t, (x, y, vx, vy)), kind one of "apex",
    "touchdown", "liftoff", "ground"; also a debugging aid.
    """
    body = body or Body()
    rules = rules or Rules()
    scenario = scenario or Scenario()
    l0, g, t_max = body.leg_length, body.gravity, scenario.t_max
    learn = online and adapt != "none" and genome is not None

    # The start apex (SPEC §1): x = 0, y = start height over the ground (0 at t = 0), vy = 0.
    t, x, y, vx = 0.0, 0.0, body.start_height, body.start_speed
    ke_prev = 0.5 * body.mass * vx * vx
    recovery = 0.0
    apexes = 0
    shortest = math.inf

    def result(fell: bool, distance: float, cause: str) -> Run:
        return Run(fell, distance, alpha, k, recovery, apexes, cause, vx, shortest)

    while True:
        # ---- apex at time t, state (x, y, vx, 0) --------------------------------------------
        if log is not None:
            log.append(("apex", t, (x, y, vx, 0.0)))
        ground = ground_at(t, scenario)  # for this flight and the stance after it
        if apexes > 0 and learn:
            assert genome is not None
            ke = 0.5 * body.mass * vx * vx
            r = (ke - ke_prev) / ke_prev
            ke_prev = ke
            if abs(r) > rules.threshold:
                alpha, k = update(genome, r, alpha, k, adapt, rules)
                recovery = t
        if not (0.0 < alpha < 90.0) or k <= 0.0:  # fall 4, against the new α and k
            return result(True, x, "range")
        sin_a = math.sin(math.radians(alpha))
        cos_a = math.cos(math.radians(alpha))
        if y - ground <= l0 * sin_a:  # fall 3
            return result(True, x, "height")

        # ---- flight down to touchdown (exact) -----------------------------------------------
        t_fall = math.sqrt(2.0 * (y - (ground + l0 * sin_a)) / g)
        if t + t_fall > t_max:
            return result(False, x + vx * (t_max - t), "flight")
        t_td = t + t_fall
        s: State = (x + vx * t_fall, ground + l0 * sin_a, vx, -g * t_fall)
        foot_x = s[0] + l0 * cos_a
        if log is not None:
            log.append(("touchdown", t_td, s))

        # ---- stance (RK4) ---------------------------------------------------------------------
        kind, t, s = stance(s, t_td, k, foot_x, ground, body, scenario)
        x, y, vx, vy = s
        if kind == "timeout":
            return result(False, x, "stance")
        shortest = min(shortest, t - t_td)
        if log is not None:
            log.append((kind, t, s))
        if kind == "ground":  # fall 1
            return result(True, x, "ground")
        if vy <= 0.0 or vx <= 0.0:  # fall 2
            return result(True, x, "liftoff")

        # ---- flight up to the next apex (exact) ---------------------------------------------
        t_rise = vy / g
        if t + t_rise > t_max:
            return result(False, x + vx * (t_max - t), "flight")
        t, x, y = t + t_rise, x + vx * t_rise, y + vy * vy / (2.0 * g)
        apexes += 1


# --------------------------------------------------------------------------------------------
# The learners (SPEC §4)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Lane:
    """One lane's outcome: the fields of the kernel's Outcome (as scalars) and three extras.

    success, recovery, alpha, k, distance, episodes: as SPEC §4 and ``sim.Outcome`` define them.
    cause, vx: the last run's :attr:`Run.cause` and :attr:`Run.vx`; shortest_stance: the shortest
    stance phase of all the lane's runs (s), to spot stances shorter than one RK4 step.
    """

    success: bool
    recovery: float
    alpha: float
    k: float
    distance: float
    episodes: int
    cause: str
    vx: float
    shortest_stance: float


def signal_offline(d: float, d_prev: float) -> float:
    """The offline signal r after a failed episode with distance ``d`` (SPEC §4).

    D_n == D_{n-1}: the signal counts as fallen with size zero (r = 0, the fall branch);
    else D_{n-1} == 0: r = +1; else r = (D_n - D_{n-1}) / D_{n-1}.
    """
    if d == d_prev:
        return 0.0
    if d_prev == 0.0:
        return 1.0
    return (d - d_prev) / d_prev


def offline(
    genome: Iterable[float],
    alpha0: float,
    k0: float,
    *,
    adapt: str = "both",
    body: Body | None = None,
    rules: Rules | None = None,
    scenario: Scenario | None = None,
) -> Lane:
    """Offline learning: episodes until one survives or ``max_episodes`` have run (SPEC §4).

    Every failed episode is followed by an update, the last one included (SPEC: "after a failed
    episode n", with no exception): when none survives, the reported α, k are those the next
    episode would have used. Recovery is the number of failed episodes before the surviving one,
    ``max_episodes`` when none survives.
    """
    rules = rules or Rules()
    genome = [float(gene) for gene in genome]
    alpha, k = float(alpha0), float(k0)
    d_prev = 0.0  # D_0
    shortest = math.inf
    for n in range(1, rules.max_episodes + 1):
        res = run(alpha, k, online=False, body=body, rules=rules, scenario=scenario)
        shortest = min(shortest, res.shortest_stance)
        if not res.fell:
            return Lane(True, n - 1.0, alpha, k, res.distance, n, res.cause, res.vx, shortest)
        r = signal_offline(res.distance, d_prev)
        alpha, k = update(genome, r, alpha, k, adapt, rules)
        d_prev = res.distance
    n = rules.max_episodes
    return Lane(False, float(n), alpha, k, res.distance, n, res.cause, res.vx, shortest)


def online(
    genome: Iterable[float],
    alpha0: float,
    k0: float,
    *,
    adapt: str = "both",
    body: Body | None = None,
    rules: Rules | None = None,
    scenario: Scenario | None = None,
) -> Lane:
    """Online learning: one run that adapts (α, k) at its apexes (SPEC §4).

    Recovery is the time of the last apex that changed a parameter (0 when none), ``t_max`` when
    the run fell.
    """
    scenario = scenario or Scenario()
    genes = [float(gene) for gene in genome]
    res = run(
        float(alpha0), float(k0), genome=genes, online=True, adapt=adapt, body=body, rules=rules,
        scenario=scenario,
    )  # fmt: skip
    recovery = scenario.t_max if res.fell else res.recovery
    return Lane(
        not res.fell, recovery, res.alpha, res.k, res.distance, 1, res.cause, res.vx,
        res.shortest_stance,
    )  # fmt: skip


def lane(
    genome: Iterable[float],
    alpha0: float,
    k0: float,
    mode: str,
    *,
    adapt: str = "both",
    body: Body | None = None,
    rules: Rules | None = None,
    scenario: Scenario | None = None,
) -> Lane:
    """One lane: ``genome`` from the start (``alpha0``, ``k0``) in ``mode`` "offline"/"online"."""
    learner = offline if mode == "offline" else online
    return learner(genome, alpha0, k0, adapt=adapt, body=body, rules=rules, scenario=scenario)
