"""The vectorized SLIP kernel: many lanes (rule set × start) in lockstep, SPEC §1, §4 and §6.

Episode of one lane (times in s, positions in m, angles in degrees):

| event     | what happens                                                                     |
|-----------|----------------------------------------------------------------------------------|
| apex      | online learning (not at the start); falls 3 and 4; the periodic-gait shortcut;   |
|           | exact ballistic descent to the touchdown height ground + l0·sin α                |
| touchdown | foot fixed at x + l0·cos α; stance starts                                        |
| stance    | RK4 steps of dt; fall 1 when y <= ground; liftoff when l returns to l0, located  |
|           | inside the step on a cubic Hermite interpolant and reached by a partial RK4 step |
| liftoff   | fall 2 when vy <= 0 or vx <= 0; exact ballistic rise to the next apex            |
| end       | fall, or t_max reached; offline: a failed episode updates (α, k) and restarts    |

Every live lane is in stance at every loop iteration, so one iteration is one RK4 step of all
live lanes and the event handlers run on the few lanes whose step crossed an event. Lanes that
finish are parked and compacted away once they are a quarter of the pool.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np

from sim import genome as gn
from sim.lanes import LanePool
from sim.params import Adapt, Body, Mode, Rules, Scenario
from sim.stance import Stepper, acceleration, hermite_root, rk4_step

PERIODIC_TOL = 1e-9  # SPEC §6: |Δy| (m) and |Δvx| (m/s) between consecutive apexes
HOLD_STEPS = 8  # steps between handler runs: batches events, costs lanes ~HOLD_STEPS/2 idle steps


@dataclass(frozen=True)
class Problem:
    """What the kernel needs besides the lanes: the model, the learner and the scenario."""

    mode: Mode
    adapt: Adapt = Adapt.BOTH
    body: Body = field(default_factory=Body)
    rules: Rules = field(default_factory=Rules)
    scenario: Scenario = field(default_factory=Scenario)


class _Held(NamedTuple):
    """Held lanes and both ends of the step in which they crossed an event (see sim.stance)."""

    idx: np.ndarray  # (m,) pool slots
    t_start: np.ndarray  # (m,) s, time at the step's start
    P0: np.ndarray  # (2, m) state at the step's start ...
    V0: np.ndarray
    A0: np.ndarray
    r2_0: np.ndarray  # (m,)
    P1: np.ndarray  # (2, m) ... and at its end
    V1: np.ndarray
    r2_1: np.ndarray
    w: np.ndarray  # (m,) the stance constants, which parking overwrote
    wl0: np.ndarray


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


class Recorder(Protocol):
    """Receives the events of a run (used for single-lane trajectories, never in evolution)."""

    def event(
        self,
        kind: str,
        lane: np.ndarray,
        t: np.ndarray,
        x: np.ndarray,
        y: np.ndarray,
        vx: np.ndarray,
        alpha: np.ndarray,
        k: np.ndarray,
        episode: np.ndarray,
    ) -> None: ...

    def stance(
        self, lane: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray, episode: np.ndarray
    ) -> None: ...


def run_lanes(
    genes: np.ndarray,
    alpha0: np.ndarray,
    k0: np.ndarray,
    problem: Problem,
    recorder: Recorder | None = None,
) -> Outcome:
    """Run every lane to its end.

    genes: (n, 10) validated rule sets; alpha0 (deg) and k0 (N/m): (n,) start parameters.
    """
    return _Kernel(genes, alpha0, k0, problem, recorder).run()


class _Kernel:
    def __init__(
        self,
        genes: np.ndarray,
        alpha0: np.ndarray,
        k0: np.ndarray,
        problem: Problem,
        recorder: Recorder | None,
    ) -> None:
        n = alpha0.size
        self.genes = genes
        self.p = problem
        self.body = problem.body
        self.sc = problem.scenario
        self.rec = recorder
        self.online = problem.mode == Mode.ONLINE
        self.pool = LanePool(alpha0, k0)
        self.stepper = Stepper(n, problem.scenario.dt, problem.body.gravity)
        self.step = 0
        self.min_deadline = 0
        self.stash: list[_Held] = []  # one entry per step with held lanes
        self.held = 0  # lanes in the stash
        self.handled_at = 0  # step of the last handler run
        self.out_success = np.zeros(n, dtype=bool)
        self.out_recovery = np.zeros(n)
        self.out_alpha = np.zeros(n)
        self.out_k = np.zeros(n)
        self.out_distance = np.zeros(n)
        self.out_episodes = np.zeros(n, dtype=np.int64)
        self.out_hops = np.zeros(n, dtype=np.int64)

    # ---------------------------------------------------------------- main loop
    def run(self) -> Outcome:
        pool = self.pool
        self._start_episode(np.arange(pool.n))
        self.min_deadline = int(pool.deadline.min())
        l0sq = self.body.leg_length**2
        while pool.n - pool.dead > 0:
            n, nxt = pool.n, pool.nxt
            self.stepper.step(pool.cur, nxt, pool.w, pool.wl0, n)
            self.step += 1
            flags = nxt.r2[:n] >= l0sq
            flags |= nxt.P[1, :n] <= 0.0
            if self.step >= self.min_deadline:
                flags |= pool.deadline <= self.step
            idx = np.flatnonzero(flags)
            if idx.size:
                self._hold(idx)
            pool.swap()
            if self.held and (
                self.step - self.handled_at >= HOLD_STEPS or self.held >= pool.n - pool.dead
            ):
                self._handle_held()
                self.handled_at = self.step
                self.min_deadline = int(pool.deadline.min())
                if pool.dead * 4 > pool.n:
                    pool.compact()
            if self.rec is not None:
                self._record_stance()
        return Outcome(
            self.out_success, self.out_recovery, self.out_alpha, self.out_k,
            self.out_distance, self.out_episodes, self.out_hops,
        )  # fmt: skip

    # ---------------------------------------------------------------- stance events
    def _hold(self, idx: np.ndarray) -> None:
        """Lanes whose last step crossed liftoff, the ground or t_max: keep both ends of the
        step and park the lanes until the handlers run (each lane keeps its own clock, so the
        wait changes nothing in its results)."""
        pool, cur, nxt = self.pool, self.pool.cur, self.pool.nxt
        t_start = pool.t_td[idx] + (self.step - 1 - pool.step0[idx]) * self.sc.dt
        self.stash.append(
            _Held(idx, t_start, cur.P[:, idx], cur.V[:, idx], cur.A[:, idx], cur.r2[idx],
                  nxt.P[:, idx], nxt.V[:, idx], nxt.r2[idx], pool.w[idx], pool.wl0[idx])
        )  # fmt: skip
        pool.park(idx, nxt, self.body.gravity, self.body.leg_length)
        pool.held[idx] = True
        self.held += idx.size

    def _handle_held(self) -> None:
        """Locate the event inside each held lane's step and run the handlers, all at once."""
        pool, dt, l0sq = self.pool, self.sc.dt, self.body.leg_length**2
        held = _Held(*(np.concatenate(f, axis=-1) for f in zip(*self.stash, strict=True)))
        self.stash.clear()
        self.held = 0
        idx, t_start, P0, V0, A0, r2_0, P1, V1, r2_1, w, wl0 = held
        pool.held[idx] = False
        pool.w[idx], pool.wl0[idx] = w, wl0

        theta = np.full(idx.size, np.inf)
        lifted = r2_1 >= l0sq
        if lifted.any():  # q = l² − l0², dq/dt = 2 (X U + Y W)
            dq0 = 2 * dt * (P0[0] * V0[0] + P0[1] * V0[1])
            dq1 = 2 * dt * (P1[0] * V1[0] + P1[1] * V1[1])
            # A leg still shortening at the step's start (a stance shorter than one step) has
            # two crossings, touchdown and liftoff: search for the later one, from the end.
            root = hermite_root(r2_0 - l0sq, dq0, r2_1 - l0sq, dq1, from_end=dq0 < 0.0)
            theta = np.where(lifted, root, theta)
        grounded = P1[1] <= 0.0
        hit_ground = np.zeros(idx.size, dtype=bool)
        if grounded.any():  # q = Y, dq/dt = W
            root = hermite_root(P0[1], dt * V0[1], P1[1], dt * V1[1])
            hit_ground = grounded & (root < theta)
            theta = np.where(hit_ground, root, theta)
        t_event = t_start + theta * dt
        happens = np.isfinite(theta) & (t_event <= self.sc.t_max)
        # Lanes without an event by t_max survive; their state is taken at t_max itself.
        theta = np.where(happens, theta, np.clip((self.sc.t_max - t_start) / dt, 0.0, 1.0))
        Pe, Ve, _, _ = rk4_step(P0, V0, A0, w, wl0, theta * dt, self.body.gravity)
        x_event = pool.foot[idx] + Pe[0]

        over = ~happens
        if over.any():
            t_end = np.full(int(over.sum()), self.sc.t_max)
            self._end(idx[over], x_event[over], t_end, survived=True)
        fell = happens & hit_ground
        if fell.any():
            self._end(idx[fell], x_event[fell], t_event[fell], survived=False)
        up = happens & ~hit_ground
        if up.any():
            y = pool.ground[idx[up]] + Pe[1, up]
            self._liftoff(idx[up], t_event[up], x_event[up], y, Ve[0, up], Ve[1, up])

    def _liftoff(
        self, idx: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray, vx: np.ndarray,
        vy: np.ndarray,
    ) -> None:  # fmt: skip
        """Fall 2, else the exact ballistic rise to the apex."""
        pool, g = self.pool, self.body.gravity
        self.out_hops[pool.lane[idx]] += 1
        self._record("liftoff", idx, t, x, y, vx)
        bad = (vy <= 0.0) | (vx <= 0.0)
        if bad.any():
            self._end(idx[bad], x[bad], t[bad], survived=False)
            ok = ~bad
            idx, t, x, y, vx, vy = idx[ok], t[ok], x[ok], y[ok], vx[ok], vy[ok]
        rise = vy / g
        t_apex = t + rise
        late = t_apex > self.sc.t_max
        if late.any():
            t_end = np.full(int(late.sum()), self.sc.t_max)
            self._end(idx[late], x[late] + vx[late] * (t_end - t[late]), t_end, survived=True)
            ok = ~late
            idx, t, x, y, vx, rise, t_apex = (
                idx[ok],
                t[ok],
                x[ok],
                y[ok],
                vx[ok],
                rise[ok],
                t_apex[ok],
            )
        self._apex(idx, t_apex, x + vx * rise, y + 0.5 * g * rise * rise, vx, start=False)

    # ---------------------------------------------------------------- apex and flight
    def _start_episode(self, idx: np.ndarray) -> None:
        """A new episode from the start apex: x = 0, y = start height, vx = start speed, t = 0."""
        b, pool = self.body, self.pool
        pool.has_prev[idx] = False
        pool.ke_prev[idx] = 0.5 * b.mass * b.start_speed**2
        zeros = np.zeros(idx.size)
        self._apex(
            idx, zeros, zeros.copy(), np.full(idx.size, b.start_height),
            np.full(idx.size, b.start_speed), start=True,
        )  # fmt: skip

    def _apex(
        self, idx: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray, vx: np.ndarray,
        start: bool,
    ) -> None:  # fmt: skip
        """Online learning, falls 3 and 4, the shortcut, then the descent to touchdown."""
        pool, b = self.pool, self.body
        ground = self.sc.ground_at(t)
        changed = np.zeros(idx.size, dtype=bool)
        if self.online and not start:
            changed = self._learn_online(idx, t, vx)
        alpha, k = pool.alpha[idx], pool.k[idx]
        self._record("apex", idx, t, x, y, vx)
        out_of_range = (alpha <= 0.0) | (alpha >= 90.0) | (k <= 0.0)
        leg_height = b.leg_length * np.sin(np.radians(alpha))
        bad = out_of_range | (y - ground <= leg_height)
        if bad.any():
            self._end(idx[bad], x[bad], t[bad], survived=False)
            ok = ~bad
            idx, t, x, y, vx, ground, changed = (
                idx[ok], t[ok], x[ok], y[ok], vx[ok], ground[ok], changed[ok]
            )  # fmt: skip
            alpha, k, leg_height = alpha[ok], k[ok], leg_height[ok]
        if self.sc.shortcut and not start:
            t, x = self._skip_periodic(idx, t, x, y, vx, ground, changed)
        pool.prev_t[idx], pool.prev_x[idx], pool.prev_y[idx] = t, x, y
        pool.prev_vx[idx], pool.prev_ground[idx], pool.has_prev[idx] = vx, ground, True
        self._touchdown(idx, t, x, y - ground - leg_height, vx, ground, alpha, k)

    def _learn_online(self, idx: np.ndarray, t: np.ndarray, vx: np.ndarray) -> np.ndarray:
        """SPEC §4 online: r from the apex kinetic energies; returns which lanes changed."""
        pool = self.pool
        ke = 0.5 * self.body.mass * vx * vx
        r = (ke - pool.ke_prev[idx]) / pool.ke_prev[idx]
        pool.ke_prev[idx] = ke
        change = np.abs(r) > self.p.rules.threshold
        if not change.any() or self.p.adapt == Adapt.NONE:
            return np.zeros(idx.size, dtype=bool)
        lanes = idx[change]
        self._apply_rules(lanes, r[change])
        pool.last_change[lanes] = t[change]
        return change

    def _apply_rules(self, idx: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Δα, Δk of SPEC §3 for signals r, added to the lanes' parameters (as adapt allows)."""
        pool = self.pool
        d_alpha, d_k = gn.rule_deltas(self.genes[pool.lane[idx]], r, self.p.rules)
        if not self.p.adapt.angle:
            d_alpha = np.zeros_like(d_alpha)
        if not self.p.adapt.stiffness:
            d_k = np.zeros_like(d_k)
        pool.alpha[idx] += d_alpha
        pool.k[idx] += d_k
        return d_alpha, d_k

    def _skip_periodic(
        self, idx: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray, vx: np.ndarray,
        ground: np.ndarray, changed: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """SPEC §6: on a repeating apex, skip whole strides up to the next terrain change or t_max.

        Skips N strides of period T and length L so that the apex stays strictly before the limit;
        the stride that reaches the limit is simulated as usual.
        """
        pool, sc = self.pool, self.sc
        periodic = (
            pool.has_prev[idx]
            & ~changed
            & (pool.prev_ground[idx] == ground)
            & (np.abs(y - pool.prev_y[idx]) <= PERIODIC_TOL)
            & (np.abs(vx - pool.prev_vx[idx]) <= PERIODIC_TOL)
        )
        if not periodic.any():
            return t, x
        j = np.flatnonzero(periodic)
        period = t[j] - pool.prev_t[idx[j]]
        length = x[j] - pool.prev_x[idx[j]]
        before_step = (t[j] < sc.step_time) & (sc.step_height != 0.0)
        limit = np.where(before_step, sc.step_time, sc.t_max)
        strides = np.maximum(np.ceil((limit - t[j]) / period) - 1.0, 0.0)
        t, x = t.copy(), x.copy()
        t[j] += strides * period
        x[j] += strides * length
        return t, x

    def _touchdown(
        self, idx: np.ndarray, t: np.ndarray, x: np.ndarray, drop: np.ndarray, vx: np.ndarray,
        ground: np.ndarray, alpha: np.ndarray, k: np.ndarray,
    ) -> None:  # fmt: skip
        """Exact fall of ``drop`` metres from the apex; the stance starts at the touchdown."""
        pool, b, sc = self.pool, self.body, self.sc
        fall_time = np.sqrt(2.0 * drop / b.gravity)
        t_td = t + fall_time
        late = t_td > sc.t_max
        if late.any():
            t_end = np.full(int(late.sum()), sc.t_max)
            self._end(idx[late], x[late] + vx[late] * (t_end - t[late]), t_end, survived=True)
            ok = ~late
            idx, t_td, x, vx, fall_time = idx[ok], t_td[ok], x[ok], vx[ok], fall_time[ok]
            ground, alpha, k = ground[ok], alpha[ok], k[ok]
        if not idx.size:
            return
        rad = np.radians(alpha)
        X, Y = -b.leg_length * np.cos(rad), b.leg_length * np.sin(rad)
        pool.foot[idx] = x + vx * fall_time - X
        pool.ground[idx] = ground
        pool.t_td[idx] = t_td
        pool.step0[idx] = self.step
        pool.deadline[idx] = self.step + np.ceil((sc.t_max - t_td) / sc.dt).astype(np.int64)
        w = k / b.mass
        pool.w[idx], pool.wl0[idx] = w, w * b.leg_length
        s = pool.cur
        s.P[0, idx], s.P[1, idx] = X, Y
        s.V[0, idx], s.V[1, idx] = vx, -b.gravity * fall_time
        A, r2 = acceleration(s.P[:, idx], w, w * b.leg_length, b.gravity)
        s.A[:, idx], s.r2[idx] = A, r2
        self._record("touchdown", idx, t_td, x + vx * fall_time, ground + Y, vx)

    # ---------------------------------------------------------------- run and episode end
    def _end(self, idx: np.ndarray, x: np.ndarray, t: np.ndarray, survived: bool) -> None:
        """A run ended at (t, x): online it is final; offline a failure may start a new episode."""
        if not idx.size:
            return
        pool, rules = self.pool, self.p.rules
        self._record("survive" if survived else "fall", idx, t, x, np.full(idx.size, np.nan))
        if self.online:
            recovery = pool.last_change[idx] if survived else np.full(idx.size, self.sc.t_max)
            self._finish(idx, survived, recovery, x, episodes=1)
            return
        if survived:
            self._finish(idx, True, pool.failures[idx].astype(float), x, pool.failures[idx] + 1)
            return
        d_prev = pool.d_prev[idx]
        pool.failures[idx] += 1
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(x == d_prev, 0.0, np.where(d_prev == 0.0, 1.0, (x - d_prev) / d_prev))
        pool.d_prev[idx] = x
        d_alpha, d_k = self._apply_rules(idx, r)
        done = pool.failures[idx] >= rules.max_episodes
        if self.sc.shortcut:  # an unchanged repeat of an equal-distance episode repeats forever
            done |= (x == d_prev) & (d_alpha == 0.0) & (d_k == 0.0)
        if done.any():
            cap = np.full(int(done.sum()), float(rules.max_episodes))
            self._finish(idx[done], False, cap, x[done], episodes=rules.max_episodes)
        again = idx[~done]
        if again.size:
            self._start_episode(again)

    def _finish(
        self, idx: np.ndarray, success: bool, recovery: np.ndarray, distance: np.ndarray,
        episodes: int | np.ndarray,
    ) -> None:  # fmt: skip
        pool = self.pool
        lanes = pool.lane[idx]
        self.out_success[lanes] = success
        self.out_recovery[lanes] = recovery
        self.out_alpha[lanes] = pool.alpha[idx]
        self.out_k[lanes] = pool.k[idx]
        self.out_distance[lanes] = distance
        self.out_episodes[lanes] = episodes
        pool.retire(idx, pool.cur, self.body.gravity, self.body.leg_length)

    # ---------------------------------------------------------------- recording
    def _record(
        self, kind: str, idx: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray,
        vx: np.ndarray | None = None,
    ) -> None:  # fmt: skip
        if self.rec is None or not idx.size:
            return
        pool = self.pool
        vx = np.full(idx.size, np.nan) if vx is None else vx
        episode = pool.failures[idx] + 1
        self.rec.event(kind, pool.lane[idx], t, x, y, vx, pool.alpha[idx], pool.k[idx], episode)

    def _record_stance(self) -> None:
        assert self.rec is not None
        pool = self.pool
        live = np.flatnonzero(pool.alive & ~pool.held)
        if live.size:
            s = pool.cur
            t = pool.t_td[live] + (self.step - pool.step0[live]) * self.sc.dt
            x, y = pool.foot[live] + s.P[0, live], pool.ground[live] + s.P[1, live]
            self.rec.stance(pool.lane[live], t, x, y, pool.failures[live] + 1)
