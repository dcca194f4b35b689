"""Stance phase: the spring-mass dynamics, one classic RK4 step over many lanes at once.

State per lane, relative to the foot on the ground (SPEC §1):

| row  | symbol | meaning                                 | unit |
|------|--------|-----------------------------------------|------|
| P[0] | X      | x − x_foot                              | m    |
| P[1] | Y      | y − ground                              | m    |
| V[0] | U      | horizontal velocity                     | m/s  |
| V[1] | W      | vertical velocity                       | m/s  |

Acceleration: a = (k/m)(l0/l − 1)·(X, Y) − (0, g) with l = |(X, Y)|. Per lane the constants are
``w = k/m`` (1/s²) and ``wl0 = w·l0`` (m/s²). Arrays P, V, A are shape (2, n); w, wl0, r2 are (n,).

Classic RK4 on the first-order system (P, V) for a second-order ODE P'' = a(P) reduces exactly to
    P2 = P + h/2·V,             a2 = a(P2)
    P3 = P2 + h²/4·a1,          a3 = a(P3)
    P4 = P + h·V + h²/2·a2,     a4 = a(P4)
    P' = P + h·V + h²/6·(a1 + a2 + a3)
    V' = V + h/6·(a1 + 2a2 + 2a3 + a4)
(the velocity stages of classic RK4 substituted into the position stages), which is the same
scheme with fewer array operations.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def acceleration(
    P: np.ndarray, w: np.ndarray, wl0: np.ndarray, gravity: float
) -> tuple[np.ndarray, np.ndarray]:
    """Spring-mass acceleration (2, n) and squared leg length r2 = X² + Y² (n,), allocating."""
    r2 = P[0] * P[0] + P[1] * P[1]
    f = wl0 / np.sqrt(r2) - w
    A = P * f
    A[1] -= gravity
    return A, r2


def rk4_step(
    P: np.ndarray,
    V: np.ndarray,
    A1: np.ndarray,
    w: np.ndarray,
    wl0: np.ndarray,
    h: float | np.ndarray,
    gravity: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One RK4 step of size h (s; a scalar or one per lane) from (P, V) with a1 = A1 = a(P).

    Returns (P', V', a(P'), r2(P')). Allocates; used for partial steps on small lane subsets.
    The hot loop uses :class:`Stepper`, the same formulas without allocation.
    """
    P2 = P + (h / 2) * V
    A2, _ = acceleration(P2, w, wl0, gravity)
    P3 = P2 + (h * h / 4) * A1
    A3, _ = acceleration(P3, w, wl0, gravity)
    PhV = P + h * V
    P4 = PhV + (h * h / 2) * A2
    A4, _ = acceleration(P4, w, wl0, gravity)
    Pn = PhV + (h * h / 6) * (A1 + A2 + A3)
    Vn = V + (h / 6) * (A1 + 2 * (A2 + A3) + A4)
    An, r2n = acceleration(Pn, w, wl0, gravity)
    return Pn, Vn, An, r2n


class StanceState:
    """One buffer of stance state for up to ``capacity`` lanes (rows as in the table above)."""

    def __init__(self, capacity: int) -> None:
        self.P = np.zeros((2, capacity))
        self.V = np.zeros((2, capacity))
        self.A = np.zeros((2, capacity))
        self.r2 = np.zeros(capacity)

    def compact(self, keep: np.ndarray) -> None:
        """Move the lanes ``keep`` (ascending indices) to the front, in order."""
        m = keep.size
        self.P[:, :m] = self.P[:, keep]
        self.V[:, :m] = self.V[:, keep]
        self.A[:, :m] = self.A[:, keep]
        self.r2[:m] = self.r2[keep]


class Stepper:
    """Full RK4 steps of size ``dt`` from one :class:`StanceState` into another, in place.

    Lanes are stepped in blocks of ``BLOCK`` so that a block's working set stays in cache. The
    array views each block needs are built once per (states, constants, lane count) and reused:
    with few lanes left a step is some fifty NumPy calls on tiny arrays, and building views every
    step would cost as much again. Arithmetic is the same as :func:`rk4_step` with a scalar h.
    """

    #: Lanes per block: the step's working set (about 20 arrays of a block) then stays in cache.
    BLOCK = 8192

    def __init__(self, capacity: int, dt: float, gravity: float) -> None:
        self.dt = dt
        self.gravity = gravity
        size = max(1, min(capacity, self.BLOCK))
        self._scratch2 = np.empty((5, 2, size))
        self._scratch1 = np.empty((2, size))
        self._plans: dict[tuple[int, ...], list[tuple[Any, ...]]] = {}

    def step(
        self, state: StanceState, out: StanceState, w: np.ndarray, wl0: np.ndarray, n: int
    ) -> None:
        """Advance lanes [0, n) of ``state`` by dt into ``out``; w, wl0: shape (n,)."""
        key = (id(state), id(out), id(w), id(wl0), n)
        plan = self._plans.get(key)
        if plan is None:
            if len(self._plans) >= 2:  # the pool swaps its two states; anything else is stale
                self._plans.clear()
            plan = self._plans[key] = self._plan(state, out, w, wl0, n)
        for args in plan:
            _rk4_block(*args)

    def _plan(
        self, state: StanceState, out: StanceState, w: np.ndarray, wl0: np.ndarray, n: int
    ) -> list[tuple[Any, ...]]:
        """The argument tuple of :func:`_rk4_block` for every block of lanes [0, n)."""
        plan = []
        for lo in range(0, n, self.BLOCK):
            b = slice(lo, min(n, lo + self.BLOCK))
            m = b.stop - b.start
            Ps, A2, A3, A4, T = (s[:, :m] for s in self._scratch2)
            r2, f = (s[:m] for s in self._scratch1)
            P, oP, oA = state.P[:, b], out.P[:, b], out.A[:, b]
            plan.append(
                (P, P[0], P[1], state.V[:, b], state.A[:, b], w[b], wl0[b],
                 oP, oP[0], oP[1], out.V[:, b], oA, oA[1], out.r2[b],
                 Ps, Ps[0], Ps[1], A2, A2[1], A3, A3[1], A4, A4[1], T, r2, f,
                 self.dt, self.gravity)
            )  # fmt: skip
        return plan


def _rk4_block(
    P: np.ndarray, X: np.ndarray, Y: np.ndarray, V: np.ndarray, A1: np.ndarray,
    w: np.ndarray, wl0: np.ndarray,
    oP: np.ndarray, oX: np.ndarray, oY: np.ndarray, oV: np.ndarray, oA: np.ndarray,
    oAY: np.ndarray, o_r2: np.ndarray,
    Ps: np.ndarray, PsX: np.ndarray, PsY: np.ndarray, A2: np.ndarray, A2Y: np.ndarray,
    A3: np.ndarray, A3Y: np.ndarray, A4: np.ndarray, A4Y: np.ndarray, T: np.ndarray,
    r2: np.ndarray, f: np.ndarray, h: float, g: float,
) -> None:  # fmt: skip
    """One RK4 step of a block (see the module docstring); scratch arrays are overwritten."""
    mul, add = np.multiply, np.add
    mul(V, h / 2, out=T)
    add(P, T, out=Ps)  # P2
    _acc(Ps, PsX, PsY, w, wl0, A2, A2Y, r2, f, g)
    mul(A1, h * h / 4, out=T)
    add(Ps, T, out=Ps)  # P3
    _acc(Ps, PsX, PsY, w, wl0, A3, A3Y, r2, f, g)
    mul(V, h, out=T)
    add(P, T, out=oP)  # P + hV, kept in oP
    mul(A2, h * h / 2, out=T)
    add(oP, T, out=Ps)  # P4
    _acc(Ps, PsX, PsY, w, wl0, A4, A4Y, r2, f, g)
    add(A2, A3, out=A2)  # a2 + a3
    add(A1, A2, out=T)  # a1 + a2 + a3
    mul(T, h * h / 6, out=T)
    add(oP, T, out=oP)  # P'
    add(A1, A4, out=A3)
    add(A3, A2, out=A3)
    add(A3, A2, out=A3)  # a1 + 2(a2 + a3) + a4
    mul(A3, h / 6, out=A3)
    add(V, A3, out=oV)  # V'
    _acc(oP, oX, oY, w, wl0, oA, oAY, o_r2, f, g)


def _acc(
    P: np.ndarray, X: np.ndarray, Y: np.ndarray, w: np.ndarray, wl0: np.ndarray,
    A: np.ndarray, AY: np.ndarray, r2: np.ndarray, f: np.ndarray, g: float,
) -> None:  # fmt: skip
    """A = (wl0/l − w)·P − (0, g) and r2 = l², in place (f is scratch)."""
    np.multiply(X, X, out=r2)
    np.multiply(Y, Y, out=f)
    np.add(r2, f, out=r2)
    np.sqrt(r2, out=f)
    np.divide(wl0, f, out=f)
    np.subtract(f, w, out=f)
    np.multiply(P, f, out=A)
    np.subtract(AY, g, out=AY)


def hermite_root(
    q0: np.ndarray,
    dq0: np.ndarray,
    q1: np.ndarray,
    dq1: np.ndarray,
    from_end: np.ndarray | None = None,
) -> np.ndarray:
    """Fraction θ ∈ [0, 1] of a step where q crosses zero, from a cubic Hermite interpolant.

    q0, q1: the function at the step's ends; dq0, dq1: its derivative there times the step
    length (so all four share q's unit). The cubic c0 + c1·θ + c2·θ² + c3·θ³ matches all four;
    Newton's method starts from the linear guess, or from θ = 1 where ``from_end`` is set (to
    find the later of two crossings). Shapes (n,). The interpolant's error is O(dt⁴), far below
    the RK4 step's own.
    """
    c2 = 3.0 * (q1 - q0) - 2.0 * dq0 - dq1
    c3 = 2.0 * (q0 - q1) + dq0 + dq1
    span = q0 - q1
    theta = np.minimum(np.maximum(q0 / np.where(span == 0.0, 1.0, span), 0.0), 1.0)
    if from_end is not None:
        theta = np.where(from_end, 1.0, theta)
    for _ in range(5):
        q = ((c3 * theta + c2) * theta + dq0) * theta + q0
        dq = (3.0 * c3 * theta + 2.0 * c2) * theta + dq0
        dq = np.where(dq == 0.0, 1.0, dq)
        theta = np.minimum(np.maximum(theta - q / dq, 0.0), 1.0)
    return theta
