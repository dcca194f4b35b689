"""Stance phase: the spring-mass dynamics, one classic RK4 step over many lanes at once.

State per lane, relative to the foot on the ground (SPEC §1), one column of a (7, n) array S:

| row  | symbol | meaning                                 | unit |
|------|--------|-----------------------------------------|------|
| S[0] | X      | x − x_foot                              | m    |
| S[1] | Y      | y − ground                              | m    |
| S[2] | U      | horizontal velocity                     | m/s  |
| S[3] | W      | vertical velocity                       | m/s  |
| S[4] | AX     | horizontal acceleration a(X, Y)         | m/s² |
| S[5] | AY     | vertical acceleration                   | m/s² |
| S[6] | r2     | squared leg length X² + Y²              | m²   |

Views: P = S[0:2], V = S[2:4], A = S[4:6]. Acceleration: a = (k/m)(l0/l − 1)·(X, Y) − (0, g)
with l = |(X, Y)|. Per lane the constants are ``w = k/m`` (1/s²) and ``wl0 = w·l0`` (m/s²),
shape (n,).

Classic RK4 on the first-order system (P, V) for a second-order ODE P'' = a(P) reduces exactly to
    P2 = P + h/2·V,             a2 = a(P2)
    P3 = P2 + h²/4·a1,          a3 = a(P3)
    P4 = P + h·V + h²/2·a2,     a4 = a(P4)
    P' = P + h·V + h²/6·(a1 + a2 + a3)
    V' = V + h/6·(a1 + 2a2 + 2a3 + a4)
(the velocity stages of classic RK4 substituted into the position stages), which is the same
scheme with fewer array operations; a(P') is computed at once, as the next step's a1.
"""

from __future__ import annotations

from typing import Any

import numpy as np

ROWS = 7  # rows of a stance state, see the table above


def acceleration(
    P: np.ndarray, w: np.ndarray, wl0: np.ndarray, gravity: float
) -> tuple[np.ndarray, np.ndarray]:
    """Spring-mass acceleration (2, n) and squared leg length r2 = X² + Y² (n,), allocating.

    The same operations, in the same order, as :func:`_acc`, so results agree bit for bit.
    """
    PP = P * P
    r2 = PP[0] + PP[1]
    f = wl0 / np.sqrt(r2) - w
    A = P * f
    A[1] -= gravity
    return A, r2


def rk4_step(
    S: np.ndarray, w: np.ndarray, wl0: np.ndarray, h: float | np.ndarray, gravity: float
) -> np.ndarray:
    """One RK4 step of size h (s; a scalar or one per lane) from states S (7, n), allocating.

    Returns the new (X, Y, U, W), shape (4, n). Used for partial steps on small lane subsets;
    the hot loop uses :class:`Stepper`, the same formulas without allocation.
    """
    P, V, A1 = S[0:2], S[2:4], S[4:6]
    hh = h * h
    P2 = P + (h / 2) * V
    A2, _ = acceleration(P2, w, wl0, gravity)
    P3 = P2 + (hh / 4) * A1
    A3, _ = acceleration(P3, w, wl0, gravity)
    PhV = P + h * V
    P4 = PhV + (hh / 2) * A2
    A4, _ = acceleration(P4, w, wl0, gravity)
    out = np.empty((4, S.shape[1]))
    out[0:2] = PhV + (hh / 6) * (A1 + A2 + A3)
    out[2:4] = V + (h / 6) * (A1 + 2 * (A2 + A3) + A4)
    return out


class StanceState:
    """One buffer of stance state for up to ``capacity`` lanes: S (7, capacity), see above."""

    def __init__(self, capacity: int) -> None:
        self.S = np.zeros((ROWS, capacity))
        self.P, self.V, self.A, self.r2 = self.S[0:2], self.S[2:4], self.S[4:6], self.S[6]

    def compact(self, keep: np.ndarray) -> None:
        """Move the lanes ``keep`` (ascending indices) to the front, in order."""
        self.S[:, : keep.size] = self.S.take(keep, axis=1)


class Stepper:
    """Full RK4 steps of size ``dt`` from one :class:`StanceState` into another, in place.

    Lanes are stepped in blocks of ``BLOCK`` so that a block's working set stays in cache. The
    array views each block needs are built once per (states, constants, lane count) and reused:
    with few lanes left a step is some fifty NumPy calls on tiny arrays, and building views
    every step would cost as much again. Constants are 0-d arrays, which NumPy takes faster
    than Python floats. Arithmetic is the same as :func:`rk4_step` with a scalar h.
    """

    #: Lanes per block: the step's working set (about 20 arrays of a block) then stays in cache.
    BLOCK = 8192

    def __init__(self, capacity: int, dt: float, gravity: float, leg_length: float) -> None:
        size = max(1, min(capacity, self.BLOCK))
        h = dt
        self._consts = tuple(np.array(c) for c in (h / 2, h * h / 4, h, h * h / 2, h * h / 6,
                                                   h / 6, gravity))  # fmt: skip
        self._l0sq = np.array(leg_length * leg_length)
        self._zero = np.array(0.0)
        self._scratch2 = np.empty((6, 2, size))
        self._scratch1 = np.empty((2, size))
        self._flags = np.empty((2, capacity), dtype=bool)
        self._plans: dict[tuple[int, ...], tuple[list[tuple[Any, ...]], tuple[Any, ...]]] = {}

    def step(
        self, state: StanceState, out: StanceState, w: np.ndarray, wl0: np.ndarray, n: int
    ) -> np.ndarray:
        """Advance lanes [0, n) of ``state`` by dt into ``out``; w, wl0: shape (n,).

        Returns the event flags (n,) bool of the new states: l >= l0 (liftoff) or Y <= 0 (the
        ground); a view into a buffer that the next call overwrites.
        """
        key = (id(state), id(out), id(w), id(wl0), n)
        plan = self._plans.get(key)
        if plan is None:
            if len(self._plans) >= 2:  # the pool swaps its two states; anything else is stale
                self._plans.clear()
            plan = self._plans[key] = self._plan(state, out, w, wl0, n)
        blocks, (r2, Y, flags, other) = plan
        for args in blocks:
            _rk4_block(*args)
        np.greater_equal(r2, self._l0sq, out=flags)
        np.less_equal(Y, self._zero, out=other)
        np.logical_or(flags, other, out=flags)
        return flags

    def _plan(
        self, state: StanceState, out: StanceState, w: np.ndarray, wl0: np.ndarray, n: int
    ) -> tuple[list[tuple[Any, ...]], tuple[Any, ...]]:
        """The arguments of :func:`_rk4_block` for every block of lanes [0, n), and the views
        of the event test."""
        blocks = []
        for lo in range(0, n, self.BLOCK):
            b = slice(lo, min(n, lo + self.BLOCK))
            m = b.stop - b.start
            Ps, A2, A3, A4, T, PP = (s[:, :m] for s in self._scratch2)
            r2, f = (s[:m] for s in self._scratch1)
            S, oS = state.S[:, b], out.S[:, b]
            blocks.append(
                (S[0:2], S[2:4], S[4:6], w[b], wl0[b], oS[0:2], oS[2:4], oS[4:6], oS[5], oS[6],
                 Ps, A2, A2[1], A3, A3[1], A4, A4[1], T, PP, r2, f, *self._consts)
            )  # fmt: skip
        test = (out.S[6, :n], out.S[1, :n], self._flags[0, :n], self._flags[1, :n])
        return blocks, test


def _rk4_block(
    P: np.ndarray, V: np.ndarray, A1: np.ndarray, w: np.ndarray, wl0: np.ndarray,
    oP: np.ndarray, oV: np.ndarray, oA: np.ndarray, oAY: np.ndarray, o_r2: np.ndarray,
    Ps: np.ndarray, A2: np.ndarray, A2Y: np.ndarray, A3: np.ndarray, A3Y: np.ndarray,
    A4: np.ndarray, A4Y: np.ndarray, T: np.ndarray, PP: np.ndarray, r2: np.ndarray,
    f: np.ndarray, h2: np.ndarray, hh4: np.ndarray, h: np.ndarray, hh2: np.ndarray,
    hh6: np.ndarray, h6: np.ndarray, g: np.ndarray,
) -> None:  # fmt: skip
    """One RK4 step of a block (see the module docstring); scratch arrays are overwritten.

    P, V, A1: (2, m) views of the state; oP, oV, oA, oAY, o_r2: of the output state; Ps, A2,
    A3, A4, T, PP (2, m), r2 and f (m,): scratch, AiY the rows of Ai. Constants (0-d): h/2,
    h²/4, h, h²/2, h²/6, h/6 (s, s²) and g (m/s²).
    """
    mul, add = np.multiply, np.add
    mul(V, h2, out=T)
    add(P, T, out=Ps)  # P2
    _acc(Ps, w, wl0, A2, A2Y, PP, r2, f, g)
    mul(A1, hh4, out=T)
    add(Ps, T, out=Ps)  # P3
    _acc(Ps, w, wl0, A3, A3Y, PP, r2, f, g)
    mul(V, h, out=T)
    add(P, T, out=oP)  # P + hV, kept in oP
    mul(A2, hh2, out=T)
    add(oP, T, out=Ps)  # P4
    _acc(Ps, w, wl0, A4, A4Y, PP, r2, f, g)
    add(A2, A3, out=A2)  # a2 + a3
    add(A1, A2, out=T)  # a1 + a2 + a3
    mul(T, hh6, out=T)
    add(oP, T, out=oP)  # P'
    add(A1, A4, out=A3)
    add(A3, A2, out=A3)
    add(A3, A2, out=A3)  # a1 + 2(a2 + a3) + a4
    mul(A3, h6, out=A3)
    add(V, A3, out=oV)  # V'
    _acc(oP, w, wl0, oA, oAY, PP, o_r2, f, g)


def _acc(
    P: np.ndarray, w: np.ndarray, wl0: np.ndarray, A: np.ndarray, AY: np.ndarray,
    PP: np.ndarray, r2: np.ndarray, f: np.ndarray, g: np.ndarray,
) -> None:  # fmt: skip
    """A = (wl0/l − w)·P − (0, g) and r2 = l², in place (PP and f are scratch)."""
    np.multiply(P, P, out=PP)
    np.add(PP[0], PP[1], out=r2)
    np.sqrt(r2, out=f)
    np.divide(wl0, f, out=f)
    np.subtract(f, w, out=f)
    np.multiply(P, f, out=A)
    np.subtract(AY, g, out=AY)


#: 0-d constants of :func:`hermite_root`: NumPy takes them faster than Python floats.
_ZERO, _ONE, _TWO, _THREE = (np.array(c) for c in (0.0, 1.0, 2.0, 3.0))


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
    find the later of two crossings). Any one shape (elementwise, e.g. (2, n) for two functions
    at once). The interpolant's error is O(dt⁴), far below the RK4 step's own. Called once per
    handler run, often on a lane or two, so it works in place on a few buffers.
    """
    mul, add = np.multiply, np.add
    c2 = 3.0 * (q1 - q0) - 2.0 * dq0 - dq1
    c3 = 2.0 * (q0 - q1) + dq0 + dq1
    c3x3, c2x2 = mul(_THREE, c3), mul(_TWO, c2)
    span = q0 - q1
    theta = np.divide(q0, np.where(span == _ZERO, _ONE, span))
    np.minimum(np.maximum(theta, _ZERO, out=theta), _ONE, out=theta)
    if from_end is not None:
        np.copyto(theta, _ONE, where=from_end)
    q, dq, zero = np.empty_like(theta), np.empty_like(theta), np.empty(theta.shape, dtype=bool)
    for _ in range(5):
        mul(c3, theta, out=q)  # q = ((c3 θ + c2) θ + dq0) θ + q0
        add(q, c2, out=q)
        mul(q, theta, out=q)
        add(q, dq0, out=q)
        mul(q, theta, out=q)
        add(q, q0, out=q)
        mul(c3x3, theta, out=dq)  # dq = (3 c3 θ + 2 c2) θ + dq0
        add(dq, c2x2, out=dq)
        mul(dq, theta, out=dq)
        add(dq, dq0, out=dq)
        np.copyto(dq, _ONE, where=np.equal(dq, _ZERO, out=zero))
        np.subtract(theta, np.divide(q, dq, out=q), out=theta)
        np.minimum(np.maximum(theta, _ZERO, out=theta), _ONE, out=theta)
    return theta
