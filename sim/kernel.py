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
from sim.stance import ROWS, Stepper, acceleration, hermite_root, rk4_step

_EVENT_ROWS = np.array([6, 1])  # rows r2 and Y of a stance state (sim.stance)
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
    ends: np.ndarray  # (2, 7, m) the state at the step's start and at its end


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
        b = problem.body
        self.p = problem
        self.body = b
        self.sc = problem.scenario
        self.rec = recorder
        self.online = problem.mode == Mode.ONLINE
        self.rule_table = _rule_table(genes, problem.rules, problem.adapt)
        self.gains = np.array([problem.rules.gain_angle, problem.rules.gain_stiffness])
        self.pool = LanePool(alpha0, k0, b.gravity, b.leg_length)
        # m: the height of the start apex over the ground there
        self.start_height = b.start_height - float(self.sc.ground_at(np.zeros(1))[0])
        self.stepper = Stepper(n, problem.scenario.dt, b.gravity, b.leg_length)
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
        self._end(*self._start_episode(np.arange(pool.n)), survived=False)
        self.min_deadline = int(pool.deadline.min())
        while pool.n - pool.dead > 0:
            flags = self.stepper.step(pool.cur, pool.nxt, pool.w, pool.wl0, pool.n)
            self.step += 1
            if self.step >= self.min_deadline:
                flags |= pool.deadline <= self.step
            if np.count_nonzero(flags):
                self._hold(flags.nonzero()[0])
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
        pool = self.pool
        ends = np.empty((2, ROWS, idx.size))
        pool.cur.S.take(idx, axis=1, out=ends[0])
        pool.nxt.S.take(idx, axis=1, out=ends[1])
        self.stash.append(_Held(idx, ends))
        pool.held_at[idx] = self.step
        pool.park(idx, pool.nxt)
        if self.rec is not None:  # held lanes are only told apart to record the stances
            pool.held[idx] = True
        self.held += idx.size

    def _handle_held(self) -> None:
        """Locate the event inside each held lane's step and run the handlers, all at once."""
        pool, dt, b = self.pool, self.sc.dt, self.body
        if len(self.stash) == 1:
            idx, ends = self.stash[0]
        else:
            idx, ends = (np.concatenate(f, axis=-1) for f in zip(*self.stash, strict=True))
        self.stash.clear()
        self.held = 0
        if self.rec is not None:
            pool.held[idx] = False
        t_start = pool.t_td[idx] + (pool.held_at[idx] - 1 - pool.step0[idx]) * dt
        # The stance constants, which parking overwrote, as the touchdown computed them.
        w = pool.k[idx] / b.mass
        wl0 = w * b.leg_length
        pool.w[idx], pool.wl0[idx] = w, wl0

        theta, hit_ground = self._event_fraction(ends)
        t_event = t_start + theta * dt
        happens = np.isfinite(theta) & (t_event <= self.sc.t_max)
        # Lanes without an event by t_max survive; their state is taken at t_max itself.
        at_t_max = np.minimum(np.maximum((self.sc.t_max - t_start) / dt, 0.0), 1.0)
        theta = np.where(happens, theta, at_t_max)
        Se = rk4_step(ends[0], w, wl0, theta * dt, b.gravity)
        x_event = pool.foot[idx] + Se[0]

        over = ~happens
        if np.count_nonzero(over):
            t_end = np.full(int(over.sum()), self.sc.t_max)
            self._end(idx[over], x_event[over], t_end, survived=True)
        fell = happens & hit_ground
        if np.count_nonzero(fell):
            self._end(idx[fell], x_event[fell], t_event[fell], survived=False)
        up = happens & ~hit_ground
        if np.count_nonzero(up):
            y = pool.ground[idx[up]] + Se[1, up]
            self._liftoff(idx[up], t_event[up], x_event[up], y, Se[2, up], Se[3, up])

    def _event_fraction(self, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fraction of the step (m,) at which the first event happened, inf for none (t_max),
        and whether that event is the ground (m,) bool; ends: (2, 7, m) as in :class:`_Held`.

        Liftoff: q = l² − l0², dq/dt = 2 (X U + Y W); the ground: q = Y, dq/dt = W. Both roots
        are found in one Hermite solve of shape (2, m).
        """
        dt, l0sq = self.sc.dt, self.body.leg_length**2
        q = ends.take(_EVENT_ROWS, axis=1)  # (2 ends, 2 functions, m): r2 and Y ...
        q[:, 0] -= l0sq  # ... minus their zero level
        PV = ends[:, 0:2] * ends[:, 2:4]
        dq = np.empty_like(q)
        np.add(PV[:, 0], PV[:, 1], out=dq[:, 0])
        dq[:, 0] *= 2 * dt
        np.multiply(ends[:, 3], dt, out=dq[:, 1])
        # A leg still shortening at the step's start (a stance shorter than one step) has two
        # crossings, touchdown and liftoff: search for the later one, from the end.
        from_end = np.zeros(q.shape[1:], dtype=bool)
        np.less(dq[0, 0], 0.0, out=from_end[0])
        lift_root, ground_root = hermite_root(q[0], dq[0], q[1], dq[1], from_end=from_end)
        S1 = ends[1]
        theta = np.where(S1[6] >= l0sq, lift_root, np.inf)
        hit_ground = (S1[1] <= 0.0) & (ground_root < theta)
        return np.where(hit_ground, ground_root, theta), hit_ground

    def _liftoff(
        self, idx: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray, vx: np.ndarray,
        vy: np.ndarray,
    ) -> None:  # fmt: skip
        """Fall 2, else the exact ballistic rise to the apex."""
        pool, g = self.pool, self.body.gravity
        self.out_hops[pool.lane[idx]] += 1
        self._record("liftoff", idx, t, x, y, vx)
        bad = (vy <= 0.0) | (vx <= 0.0)
        if np.count_nonzero(bad):
            self._end(idx[bad], x[bad], t[bad], survived=False)
            ok = ~bad
            idx, t, x, y, vx, vy = idx[ok], t[ok], x[ok], y[ok], vx[ok], vy[ok]
        rise = vy / g
        t_apex = t + rise
        late = t_apex > self.sc.t_max
        if np.count_nonzero(late):
            t_end = np.full(int(late.sum()), self.sc.t_max)
            self._end(idx[late], x[late] + vx[late] * (t_end - t[late]), t_end, survived=True)
            ok = ~late
            idx, t, x, y, vx, rise, t_apex = (
                idx[ok], t[ok], x[ok], y[ok], vx[ok], rise[ok], t_apex[ok]
            )  # fmt: skip
        self._end(*self._apex(idx, t_apex, x + vx * rise, y + 0.5 * g * rise * rise, vx), False)

    # ---------------------------------------------------------------- apex and flight
    def _start_episode(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A new episode from the start apex: x = 0, y = start height, vx = start speed, t = 0.

        Returns (idx, x, t) of the lanes whose start apex is a fall (3 or 4), for the caller.
        """
        b, pool = self.body, self.pool
        pool.has_prev[idx] = False
        if self.online:
            pool.ke_prev[idx] = 0.5 * b.mass * b.start_speed**2
        zeros = np.zeros(idx.size)
        return self._apex(
            idx, zeros, zeros, np.full(idx.size, b.start_height),
            np.full(idx.size, b.start_speed), start=True,
        )  # fmt: skip

    def _apex(
        self, idx: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray, vx: np.ndarray,
        start: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
        """Online learning, falls 3 and 4, the shortcut, then the descent to touchdown.

        Returns (idx, x, t) of the lanes that fell at this apex; the caller ends their runs.
        """
        pool = self.pool
        ground = self.sc.ground_at(t)
        changed = None
        if self.online and not start:
            changed = self._learn_online(idx, t, vx)
        k = pool.k[idx]
        self._record("apex", idx, t, x, y, vx)
        bad, rad, leg_height = self._apex_falls(pool.alpha[idx], k, y - ground)
        fell = idx[bad], x[bad], t[bad]
        if fell[0].size:
            ok = ~bad
            idx, t, x, y, vx, ground = idx[ok], t[ok], x[ok], y[ok], vx[ok], ground[ok]
            rad, k, leg_height = rad[ok], k[ok], leg_height[ok]
            changed = None if changed is None else changed[ok]
        if self.sc.shortcut and not start:
            t, x = self._skip_periodic(idx, t, x, y, vx, ground, changed)
        pool.prev_t[idx], pool.prev_x[idx], pool.prev_y[idx] = t, x, y
        pool.prev_vx[idx], pool.prev_ground[idx], pool.has_prev[idx] = vx, ground, True
        self._touchdown(idx, t, x, y - ground - leg_height, vx, ground, rad, leg_height, k)
        return fell

    def _apex_falls(
        self, alpha: np.ndarray, k: np.ndarray, height: np.ndarray | float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Falls 3 and 4 at apexes of ``height`` (m) over the ground: (fell, α in radians,
        l0·sin α in m), each of alpha's shape."""
        rad = np.radians(alpha)
        leg_height = self.body.leg_length * np.sin(rad)
        fell = (alpha <= 0.0) | (alpha >= 90.0) | (k <= 0.0) | (height <= leg_height)
        return fell, rad, leg_height

    def _learn_online(self, idx: np.ndarray, t: np.ndarray, vx: np.ndarray) -> np.ndarray | None:
        """SPEC §4 online: r from the apex kinetic energies; returns which lanes changed."""
        pool = self.pool
        ke = 0.5 * self.body.mass * vx * vx
        ke_prev = pool.ke_prev[idx]
        r = (ke - ke_prev) / ke_prev
        pool.ke_prev[idx] = ke
        change = np.abs(r) > self.p.rules.threshold
        if not np.count_nonzero(change) or self.p.adapt == Adapt.NONE:
            return None
        lanes = idx[change]
        self._apply_rules(lanes, r[change])
        pool.last_change[lanes] = t[change]
        return change

    def _rule_deltas(self, idx: np.ndarray, r: np.ndarray) -> np.ndarray:
        """(Δα in degrees, Δk in N/m) of SPEC §3 for signals r (m,), as adapt allows: (m, 2)."""
        rows = self.rule_table[self.pool.lane[idx], (r > 0.0).view(np.int8)]  # (m, 2, 3)
        fixed, step, signed_amount = rows[:, :, 0] != 0.0, rows[:, :, 1], rows[:, :, 2]
        return np.where(fixed, step, signed_amount * np.abs(r)[:, None] * self.gains)

    def _apply_rules(self, idx: np.ndarray, r: np.ndarray) -> np.ndarray:
        """Add the rule deltas for signals r (m,) to the lanes' parameters; returns them."""
        delta = self._rule_deltas(idx, r)
        self.pool.alpha[idx] += delta[:, 0]
        self.pool.k[idx] += delta[:, 1]
        return delta

    def _skip_periodic(
        self, idx: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray, vx: np.ndarray,
        ground: np.ndarray, changed: np.ndarray | None,
    ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """SPEC §6: on a repeating apex, skip whole strides up to the next terrain change or t_max.

        Skips N strides of period T and length L so that the apex stays strictly before the limit;
        the stride that reaches the limit is simulated as usual. ``changed``: lanes whose
        parameters changed at this apex (None: none).
        """
        pool, sc = self.pool, self.sc
        periodic = (
            pool.has_prev[idx]
            & (pool.prev_ground[idx] == ground)
            & (np.abs(y - pool.prev_y[idx]) <= PERIODIC_TOL)
            & (np.abs(vx - pool.prev_vx[idx]) <= PERIODIC_TOL)
        )
        if changed is not None:
            periodic &= ~changed
        if not np.count_nonzero(periodic):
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
        ground: np.ndarray, rad: np.ndarray, leg_height: np.ndarray, k: np.ndarray,
    ) -> None:  # fmt: skip
        """Exact fall of ``drop`` metres from the apex; the stance starts at the touchdown.

        rad: the angle of attack (radians); leg_height: l0·sin α (m), which the apex computed.
        """
        pool, b, sc = self.pool, self.body, self.sc
        fall_time = np.sqrt(2.0 * drop / b.gravity)
        t_td = t + fall_time
        late = t_td > sc.t_max
        if np.count_nonzero(late):
            t_end = np.full(int(late.sum()), sc.t_max)
            self._end(idx[late], x[late] + vx[late] * (t_end - t[late]), t_end, survived=True)
            ok = ~late
            idx, t_td, x, vx, fall_time = idx[ok], t_td[ok], x[ok], vx[ok], fall_time[ok]
            ground, rad, leg_height, k = ground[ok], rad[ok], leg_height[ok], k[ok]
        if not idx.size:
            return
        X = -b.leg_length * np.cos(rad)
        x_td = x + vx * fall_time
        pool.foot[idx] = x_td - X
        pool.ground[idx] = ground
        pool.t_td[idx] = t_td
        pool.step0[idx] = self.step
        pool.deadline[idx] = self.step + np.ceil((sc.t_max - t_td) / sc.dt).astype(np.int64)
        w = k / b.mass
        wl0 = w * b.leg_length
        pool.w[idx], pool.wl0[idx] = w, wl0
        S = np.empty((ROWS, idx.size))
        S[0], S[1], S[2], S[3] = X, leg_height, vx, -b.gravity * fall_time
        S[4:6], S[6] = acceleration(S[0:2], w, wl0, b.gravity)
        pool.cur.S[:, idx] = S
        self._record("touchdown", idx, t_td, x_td, ground + leg_height, vx)

    # ---------------------------------------------------------------- run and episode end
    def _end(self, idx: np.ndarray, x: np.ndarray, t: np.ndarray, survived: bool) -> None:
        """A run ended at (t, x): online it is final; offline a failure may start a new episode."""
        if not idx.size:
            return
        pool = self.pool
        self._record("survive" if survived else "fall", idx, t, x, np.full(idx.size, np.nan))
        if self.online:
            recovery = pool.last_change[idx] if survived else np.full(idx.size, self.sc.t_max)
            self._finish(idx, survived, recovery, x, episodes=1)
        elif survived:
            self._finish(idx, True, pool.failures[idx].astype(float), x, pool.failures[idx] + 1)
        else:
            self._restart(idx, x)

    def _restart(self, idx: np.ndarray, x: np.ndarray) -> None:
        """Offline, SPEC §4: the lanes' episodes failed at distances x; learn and start the next.

        A start apex can itself be a fall (α or k out of range): that episode fails at x = 0 at
        once. After one such fall with D_{n−1} = 0, every next one is the same, and
        :meth:`_fail_at_start` takes them all at once; the others loop here.
        """
        pool = self.pool
        while idx.size:
            idx = self._learn_offline(idx, x)
            fell, _, _ = self._apex_falls(pool.alpha[idx], pool.k[idx], self.start_height)
            if np.count_nonzero(fell):
                self._record_start_falls(idx[fell])
                started = idx[~fell]
                idx = idx[fell]
                steady = pool.d_prev[idx] == 0.0
                if np.count_nonzero(steady):
                    self._fail_at_start(idx[steady])
                    idx = idx[~steady]
                x = np.zeros(idx.size)
            else:
                started, idx = idx, idx[:0]
            if started.size:
                self._end(*self._start_episode(started), survived=False)  # none falls

    def _learn_offline(self, idx: np.ndarray, x: np.ndarray) -> np.ndarray:
        """SPEC §4 offline: r from the distances x of the failed episodes, the rule update, and
        the end of the lanes out of episodes; returns the lanes that go on."""
        pool, max_episodes = self.pool, self.p.rules.max_episodes
        d_prev = pool.d_prev[idx]
        pool.failures[idx] += 1
        first = d_prev == 0.0
        r = np.where(first, 1.0, (x - d_prev) / np.where(first, 1.0, d_prev))
        same = x == d_prev
        r[same] = 0.0
        pool.d_prev[idx] = x
        delta = self._apply_rules(idx, r)
        done = pool.failures[idx] >= max_episodes
        if self.sc.shortcut:  # an unchanged repeat of an equal-distance episode repeats forever
            done |= same & ~delta.any(axis=1)
        if not np.count_nonzero(done):
            return idx
        cap = np.full(int(done.sum()), float(max_episodes))
        self._finish(idx[done], False, cap, x[done], episodes=max_episodes)
        return idx[~done]

    def _fail_at_start(self, idx: np.ndarray) -> None:
        """Lanes whose start apex was a fall at x = 0 = D_{n−1}: so r = 0 and every next episode
        takes the same step Δ of (α, k), and fails at its start too until (α, k) is valid.

        All those episodes at once: (α, k) of episode j are the running sums of the steps
        (np.add.accumulate adds in order, so the sums are those of one episode at a time).
        Lanes whose parameters become valid start that episode; the others run out of episodes.
        """
        pool, max_episodes = self.pool, self.p.rules.max_episodes
        m = idx.size
        delta = self._rule_deltas(idx, np.zeros(m))  # (m, 2)
        left = max_episodes - pool.failures[idx]  # >= 1: the episode that reaches the cap
        if self.sc.shortcut:  # a zero step repeats forever: the first repeat ends the lane
            left[~delta.any(axis=1)] = 1
        seq = np.empty((2, m, int(left.max()) + 1))  # α (deg) and k (N/m) by episode j
        seq[0, :, 0], seq[1, :, 0] = pool.alpha[idx], pool.k[idx]
        seq[:, :, 1:] = delta.T[:, :, None]
        np.add.accumulate(seq, axis=2, out=seq)
        fell, _, _ = self._apex_falls(seq[0], seq[1], self.start_height)
        j = np.arange(seq.shape[2])
        ok = ~fell & (j > 0) & (j < left[:, None])
        started = ok.any(axis=1)
        end = np.where(started, ok.argmax(axis=1), left)  # the episode that starts, or the cap
        if self.rec is not None:
            for i in range(1, int(end.max())):  # the episodes between fail at their start
                now = i < end
                pool.alpha[idx[now]], pool.k[idx[now]] = seq[0, now, i], seq[1, now, i]
                pool.failures[idx[now]] += 1
                self._record_start_falls(idx[now])
            pool.failures[idx] -= end - 1
        rows = np.arange(m)
        pool.alpha[idx], pool.k[idx] = seq[0, rows, end], seq[1, rows, end]
        pool.failures[idx] += end
        over = idx[~started]
        if over.size:
            cap = np.full(over.size, float(max_episodes))
            self._finish(over, False, cap, np.zeros(over.size), episodes=max_episodes)
        if np.count_nonzero(started):
            self._end(*self._start_episode(idx[started]), survived=False)  # none falls

    def _record_start_falls(self, idx: np.ndarray) -> None:
        """Record the start apex and the fall of episodes that fail at their start apex."""
        if self.rec is None or not idx.size:
            return
        b, zeros = self.body, np.zeros(idx.size)
        y, vx = np.full(idx.size, b.start_height), np.full(idx.size, b.start_speed)
        self._record("apex", idx, zeros, zeros, y, vx)
        self._record("fall", idx, zeros, zeros, np.full(idx.size, np.nan))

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
        pool.retire(idx, pool.cur)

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


def _rule_table(genes: np.ndarray, rules: Rules, adapt: Adapt) -> np.ndarray:
    """SPEC §3 per lane, as the coefficients of Δp: shape (n, 2 branches, 2 parameters, 3).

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
