"""Stance phase: the spring-mass dynamics, one classic RK4 step, and the events inside a step.

Scalar functions on floats (compiled by Numba, no Python objects), one lane at a time. State of
a lane in stance, relative to its foot on the ground (SPEC §1):

| symbol | meaning                                  | unit |
|--------|------------------------------------------|------|
| X      | x − x_foot                               | m    |
| Y      | y − ground                               | m    |
| U      | horizontal velocity                      | m/s  |
| V      | vertical velocity                        | m/s  |
| AX, AY | acceleration a(X, Y)                     | m/s² |
| R2     | squared leg length X² + Y²               | m²   |

Acceleration: a = (k/m)(l0/l − 1)·(X, Y) − (0, g) with l = |(X, Y)|, computed from the lane's
constants ``w = k/m`` (1/s²) and ``wl0 = w·l0`` (m/s²) as (wl0/l − w)·(X, Y) − (0, g).

Classic RK4 on the first-order system (P, V) for the second-order ODE P'' = a(P), P = (X, Y),
reduces exactly to
    P2 = P + h/2·V,             a2 = a(P2)
    P3 = P2 + h²/4·a1,          a3 = a(P3)
    P4 = P + h·V + h²/2·a2,     a4 = a(P4)
    P' = P + h·V + h²/6·(a1 + a2 + a3)
    V' = V + h/6·(a1 + 2a2 + 2a3 + a4)
(the velocity stages substituted into the position stages); a(P') is computed at once, as the
next step's a1. :func:`rk4_step` is the full step of size dt (its h-constants precomputed, see
:func:`step_constants`); :func:`rk4_partial` a step of any size h, used to reach an event inside
a step. Both add in a fixed order, so every lane's result is reproducible to the last bit.
"""

from __future__ import annotations

import math

from sim.jit import njit

NEWTON_STEPS = 5  # Newton iterations of hermite_root: the cubic is monotone near its root


@njit
def step_constants(dt: float) -> tuple[float, float, float, float, float, float]:
    """(h/2, h²/4, h, h²/2, h²/6, h/6) for h = dt (s, s²): the constants of :func:`rk4_step`."""
    return dt / 2, dt * dt / 4, dt, dt * dt / 2, dt * dt / 6, dt / 6


@njit(inline="always")
def acceleration(X: float, Y: float, w: float, wl0: float, g: float) -> tuple[float, float, float]:
    """(AX, AY, R2): the spring-mass acceleration (m/s²) at (X, Y) and the squared leg length."""
    r2 = X * X + Y * Y
    f = wl0 / math.sqrt(r2) - w
    return X * f, Y * f - g, r2


@njit(inline="always")
def rk4_step(
    X: float, Y: float, U: float, V: float, AX: float, AY: float, w: float, wl0: float,
    h2: float, hh4: float, h: float, hh2: float, hh6: float, h6: float, g: float,
) -> tuple[float, float, float, float, float, float, float]:  # fmt: skip
    """One full RK4 step (see the module docstring): the new (X, Y, U, V, AX, AY, R2).

    h2 … h6: :func:`step_constants` of the step; g: gravity (m/s²).
    """
    P2x, P2y = X + U * h2, Y + V * h2
    A2x, A2y, _ = acceleration(P2x, P2y, w, wl0, g)
    P3x, P3y = P2x + AX * hh4, P2y + AY * hh4
    A3x, A3y, _ = acceleration(P3x, P3y, w, wl0, g)
    Qx, Qy = X + U * h, Y + V * h  # P + h·V
    A4x, A4y, _ = acceleration(Qx + A2x * hh2, Qy + A2y * hh2, w, wl0, g)
    Sx, Sy = A2x + A3x, A2y + A3y
    nX, nY = Qx + (AX + Sx) * hh6, Qy + (AY + Sy) * hh6
    nU = U + (((AX + A4x) + Sx) + Sx) * h6
    nV = V + (((AY + A4y) + Sy) + Sy) * h6
    nAX, nAY, nR2 = acceleration(nX, nY, w, wl0, g)
    return nX, nY, nU, nV, nAX, nAY, nR2


@njit(inline="always")
def rk4_partial(
    X: float, Y: float, U: float, V: float, AX: float, AY: float, w: float, wl0: float,
    h: float, g: float,
) -> tuple[float, float, float, float]:  # fmt: skip
    """An RK4 step of any size h (s) from a state: the new (X, Y, U, V)."""
    hh = h * h
    P2x, P2y = X + (h / 2) * U, Y + (h / 2) * V
    A2x, A2y, _ = acceleration(P2x, P2y, w, wl0, g)
    P3x, P3y = P2x + (hh / 4) * AX, P2y + (hh / 4) * AY
    A3x, A3y, _ = acceleration(P3x, P3y, w, wl0, g)
    Qx, Qy = X + h * U, Y + h * V
    A4x, A4y, _ = acceleration(Qx + (hh / 2) * A2x, Qy + (hh / 2) * A2y, w, wl0, g)
    nX = Qx + (hh / 6) * ((AX + A2x) + A3x)
    nY = Qy + (hh / 6) * ((AY + A2y) + A3y)
    nU = U + (h / 6) * ((AX + 2.0 * (A2x + A3x)) + A4x)
    nV = V + (h / 6) * ((AY + 2.0 * (A2y + A3y)) + A4y)
    return nX, nY, nU, nV


@njit
def _clip01(theta: float) -> float:
    """θ clipped to [0, 1]; NaN stays NaN."""
    if theta < 0.0:
        return 0.0
    if theta > 1.0:
        return 1.0
    return theta


@njit
def hermite_root(q0: float, dq0: float, q1: float, dq1: float, from_end: bool) -> float:
    """Fraction θ ∈ [0, 1] of a step where q crosses zero, from a cubic Hermite interpolant.

    q0, q1: the function at the step's ends; dq0, dq1: its derivative there times the step
    length (so all four share q's unit). The cubic c0 + c1·θ + c2·θ² + c3·θ³ matches all four;
    Newton's method starts from the linear guess, or from θ = 1 when ``from_end`` (to find the
    later of two crossings). The interpolant's error is O(dt⁴), far below the RK4 step's own.
    """
    c2 = 3.0 * (q1 - q0) - 2.0 * dq0 - dq1
    c3 = 2.0 * (q0 - q1) + dq0 + dq1
    c3x3, c2x2 = 3.0 * c3, 2.0 * c2
    span = q0 - q1
    theta = 1.0 if from_end else _clip01(q0 / (1.0 if span == 0.0 else span))
    for _ in range(NEWTON_STEPS):
        q = ((c3 * theta + c2) * theta + dq0) * theta + q0
        dq = (c3x3 * theta + c2x2) * theta + dq0
        theta = _clip01(theta - q / (1.0 if dq == 0.0 else dq))
    return theta


@njit
def event_fraction(
    X0: float, Y0: float, U0: float, V0: float, R20: float,
    X1: float, Y1: float, U1: float, V1: float, R21: float, l0sq: float, dt: float,
) -> tuple[float, bool]:  # fmt: skip
    """(θ, ground): the fraction of the step from state 0 to state 1 at which its first event
    happened (inf for none, when only t_max ended the step), and whether that event is fall 1.

    Liftoff: q = l² − l0², dq/dt = 2 (X U + Y V); the ground: q = Y, dq/dt = V. A leg still
    shortening at the step's start (a stance shorter than one step) crosses l = l0 twice, at
    touchdown and at liftoff: the later crossing is searched for, from the step's end.
    """
    theta = math.inf
    if R21 >= l0sq:  # noqa: SIM300 (R21 is a variable)
        dq0 = (X0 * U0 + Y0 * V0) * (2 * dt)
        dq1 = (X1 * U1 + Y1 * V1) * (2 * dt)
        theta = hermite_root(R20 - l0sq, dq0, R21 - l0sq, dq1, dq0 < 0.0)
    if Y1 <= 0.0:
        ground = hermite_root(Y0, V0 * dt, Y1, V1 * dt, False)
        if ground < theta:
            return ground, True
    return theta, False
