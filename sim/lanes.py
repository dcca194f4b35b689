"""The lane pool: per-lane bookkeeping arrays and the double-buffered stance state.

A lane is one (rule set, start condition) pair. Every live lane is always in stance: flights are
solved exactly at the events, so one loop iteration is one RK4 step of every live lane. A finished
lane is parked at a static equilibrium (it raises no events) until the next compaction removes it.
"""

from __future__ import annotations

import numpy as np

from sim.stance import ROWS, StanceState

#: Per-lane fields, shape (n,) but for ``spring`` (2, n). Compaction keeps them aligned.
FIELDS = (
    "lane",  # int: index of the lane in the caller's arrays
    "alpha",  # deg: current angle of attack
    "k",  # N/m: current stiffness
    "spring",  # (2, n): w = k/m (1/s²) and wl0 = w·l0 (m/s²) of the stance in progress
    "foot",  # m: x of the foot in the stance in progress
    "ground",  # m: ground level of the flight/stance in progress
    "t_td",  # s: time of the last touchdown
    "step0",  # int: global step index at that touchdown
    "held_at",  # int: global step index at which the lane was held (its step's end)
    "deadline",  # int: global step index at which t >= t_max
    "ke_prev",  # J: kinetic energy at the previous apex (online)
    "last_change",  # s: time of the last apex that changed a parameter (online)
    "failures",  # int: failed episodes so far (offline)
    "d_prev",  # m: distance of the previous failed episode (offline, D_0 = 0)
    "prev_t",  # s: previous apex time (shortcut)
    "prev_x",  # m: previous apex x
    "prev_y",  # m: previous apex height
    "prev_vx",  # m/s: previous apex speed
    "prev_ground",  # m: ground seen by the previous apex
    "has_prev",  # bool: a previous apex exists in this episode
    "alive",  # bool: the lane is still running
    "held",  # bool: waits, parked, for the event handlers (kept up only when recording)
)

NEVER = np.iinfo(np.int64).max


class LanePool:
    """All per-lane arrays of a kernel run; ``n`` lanes are live or parked, in slots [0, n)."""

    lane: np.ndarray
    alpha: np.ndarray
    k: np.ndarray
    spring: np.ndarray
    w: np.ndarray  # views of spring's rows
    wl0: np.ndarray
    foot: np.ndarray
    ground: np.ndarray
    t_td: np.ndarray
    step0: np.ndarray
    held_at: np.ndarray
    deadline: np.ndarray
    ke_prev: np.ndarray
    last_change: np.ndarray
    failures: np.ndarray
    d_prev: np.ndarray
    prev_t: np.ndarray
    prev_x: np.ndarray
    prev_y: np.ndarray
    prev_vx: np.ndarray
    prev_ground: np.ndarray
    has_prev: np.ndarray
    alive: np.ndarray
    held: np.ndarray

    def __init__(
        self, alpha0: np.ndarray, k0: np.ndarray, gravity: float, leg_length: float
    ) -> None:
        n = alpha0.size
        self.n = n
        self.dead = 0
        for name in FIELDS:
            setattr(self, name, np.zeros(n))
        self.lane = np.arange(n)
        self.alpha = np.array(alpha0, dtype=float)
        self.k = np.array(k0, dtype=float)
        for name in ("step0", "held_at", "deadline", "failures"):
            setattr(self, name, np.zeros(n, dtype=np.int64))
        self.spring = np.zeros((2, n))
        self.w, self.wl0 = self.spring
        self.deadline[:] = NEVER
        self.has_prev = np.zeros(n, dtype=bool)
        self.alive = np.ones(n, dtype=bool)
        self.held = np.zeros(n, dtype=bool)
        self.cur = StanceState(n)
        self.nxt = StanceState(n)
        # The parked column of the state (X = 0, Y = l0/2, at rest) and of the spring constants.
        self._park_S = np.zeros((ROWS, 1))
        self._park_S[1], self._park_S[6] = leg_length / 2, leg_length * leg_length / 4
        self._park_spring = np.array([[0.0], [gravity]])

    def swap(self) -> None:
        """The state just computed becomes the current one."""
        self.cur, self.nxt = self.nxt, self.cur

    def park(self, idx: np.ndarray, state: StanceState) -> None:
        """Put lanes ``idx`` of ``state`` at a static equilibrium that raises no events.

        At X = 0, Y = l0/2, at rest, with w = 0 and wl0 = g the spring force cancels gravity
        exactly, so RK4 keeps the lane there (see sim.stance). Used for finished lanes (until the
        next compaction) and for lanes waiting for their events to be handled.
        """
        self.deadline[idx] = NEVER
        self.spring[:, idx] = self._park_spring
        state.S[:, idx] = self._park_S

    def retire(self, idx: np.ndarray, state: StanceState) -> None:
        """Lanes ``idx`` have finished: park them for good."""
        self.park(idx, state)
        self.alive[idx] = False
        self.dead += idx.size

    def compact(self) -> None:
        """Drop parked lanes from the arrays, so that cost follows the lanes still running."""
        keep = np.flatnonzero(self.alive)
        for name in FIELDS:
            setattr(self, name, getattr(self, name)[..., keep])
        self.w, self.wl0 = self.spring
        self.cur.compact(keep)
        self.nxt.compact(keep)
        self.n = keep.size
        self.dead = 0
