"""Flight is exact and stance conserves mechanical energy (SPEC §1), checked on recorded runs."""

from __future__ import annotations

import itertools

import numpy as np

import sim

MASS, G = 80.0, 9.81
STABLE_START = (69.23, 26_000.0)  # inside the baseline's J curve


def apex_energy(tr: sim.Trajectory) -> np.ndarray:
    """Mechanical energy (J) at each apex, where vy = 0 and the spring is at rest."""
    return 0.5 * MASS * tr.apex_vx**2 + MASS * G * tr.apex_y


def test_start_energy_is_the_spec_start_state() -> None:
    tr = sim.trace(None, STABLE_START, "online", scenario=sim.Scenario(t_max=1.0))
    assert tr.apex_t[0] == 0.0 and tr.apex_x[0] == 0.0
    assert apex_energy(tr)[0] == 0.5 * MASS * 5.0**2 + MASS * G * 1.0  # 1784.8 J


def test_energy_is_conserved_through_stance_to_rk4_accuracy() -> None:
    """RK4's global error is O(dt⁴): 1 ms keeps energy to ~1e-9, 0.1 ms to ~1e-13."""
    for dt, tol in ((1e-3, 1e-8), (1e-4, 1e-12)):
        tr = sim.trace(
            None, STABLE_START, "online", scenario=sim.Scenario(t_max=20.0, dt=dt, shortcut=False)
        )
        assert tr.success and tr.apex_t.size > 40
        energy = apex_energy(tr)
        assert np.max(np.abs(energy / energy[0] - 1.0)) < tol


def test_flight_follows_the_exact_parabola() -> None:
    """Apex → touchdown: y drops by g·τ²/2 and x advances by vx·τ, exactly, and the touchdown
    height is l0·sin α."""
    tr = sim.trace(None, STABLE_START, "online", scenario=sim.Scenario(t_max=5.0))
    lines = _events(tr)
    pairs = [(a, b) for a, b in itertools.pairwise(lines) if a[0] == "apex"]
    assert len(pairs) > 5
    leg_height = np.sin(np.radians(STABLE_START[0]))
    for (_, ta, _, ya), (kind, tb, _, yb) in pairs:
        assert kind == "touchdown"
        tau = tb - ta
        assert abs(yb - leg_height) < 1e-12
        assert abs((ya - yb) - 0.5 * G * tau**2) < 1e-12
    vx = tr.apex_vx[: len(pairs)]
    taus = np.array([b[1] - a[1] for a, b in pairs])
    dx = np.array([b[2] - a[2] for a, b in pairs])
    np.testing.assert_allclose(dx, vx * taus, rtol=1e-12)


def test_apex_is_the_top_of_the_flight_from_liftoff() -> None:
    """Between liftoff and apex the path rises monotonically and peaks at the recorded apex."""
    tr = sim.trace(None, STABLE_START, "online", scenario=sim.Scenario(t_max=3.0))
    for t_apex, y_apex in zip(tr.apex_t[1:], tr.apex_y[1:], strict=True):
        window = (tr.path_t > t_apex - 0.05) & (tr.path_t < t_apex + 0.05)
        assert np.max(tr.path_y[window]) <= y_apex + 1e-12


def _events(tr: sim.Trajectory) -> list[tuple[str, float, float, float]]:
    """(kind, t, x, y) of the apexes and touchdowns, in order."""
    return [(e.kind, e.t, e.x, e.y) for e in tr.events if e.kind in ("apex", "touchdown")]


def test_a_trace_draws_every_stride_even_where_the_shortcut_would_skip() -> None:
    """A periodic baseline gait meets a 0.5 m step down at 20 s: sim.evaluate's shortcut skips
    strides up to the step, the trace draws them all and its path stays above the ground (a
    skipped stretch drawn as one flight once dipped to y = -769 m)."""
    scenario = sim.Scenario(t_max=40.0, step_time=20.0, step_height=-0.5)
    tr = sim.trace(None, STABLE_START, "online", scenario=scenario)
    before = tr.apex_t[tr.apex_t < scenario.step_time]
    periods = np.diff(before)
    assert periods.max() < 1.1 * np.median(periods)  # no stride left out before the step
    assert tr.path_y.min() >= scenario.step_height
    grid = sim.Grid(sim.Axis(STABLE_START[0], STABLE_START[0], 1),
                    sim.Axis(STABLE_START[1], STABLE_START[1], 1))  # fmt: skip
    evaluation = sim.evaluate(None, "online", grid=grid, scenario=scenario)
    assert evaluation.hops < len(tr.apex_t)  # the evaluation did skip strides
    assert tr.success == bool(evaluation.success[0, 0, 0])
    assert np.isclose(tr.distance, evaluation.distance[0, 0, 0], rtol=1e-7)
