"""The non-adapting model on SPEC's default grid (SPEC §4 reference figures, §7 'J' curve)."""

from __future__ import annotations

import numpy as np
import pytest

import sim


@pytest.fixture(scope="module")
def online() -> sim.Evaluation:
    return sim.evaluate(None, "online")


@pytest.mark.parametrize("mode", ["offline", "online"])
def test_baseline_reference_figures(mode: str) -> None:
    """45 ± 2 of 1,600 starts survive; mean recovery 97.19 ± 0.1 (episodes or seconds)."""
    ev = sim.evaluate(None, mode)
    successes = int(ev.success.sum())
    assert abs(successes - 45) <= 2
    assert abs(float(ev.mean_recovery[0]) - 97.19) <= 0.1
    # Without adaptation a start either survives at once or never: recovery is 0 or the cap.
    assert set(np.unique(ev.recovery)) <= {0.0, 100.0}


def test_baseline_is_the_same_map_offline_and_online(online: sim.Evaluation) -> None:
    offline = sim.evaluate(None, "offline")
    np.testing.assert_array_equal(offline.success, online.success)


def test_baseline_map_is_a_j_curve(online: sim.Evaluation) -> None:
    """Stable starts form one band: higher angles need higher stiffness; none at 90°."""
    success = online.success[0]
    assert not success[-1].any()  # the 90° row falls at once
    rows = np.flatnonzero(success.any(axis=1))
    mean_k_index = [np.flatnonzero(success[r]).mean() for r in rows]
    assert np.all(np.diff(mean_k_index) >= 0)  # stiffness rises with angle along the band
    assert mean_k_index[-1] - mean_k_index[0] > 30
    alpha, _ = online.grid.starts()
    assert 45.0 < alpha.reshape(online.grid.shape)[rows, 0].min() < 60.0
    assert 75.0 < alpha.reshape(online.grid.shape)[rows, 0].max() < 80.0


def test_dt_one_ms_agrees_with_a_tenth_of_a_ms(online: sim.Evaluation) -> None:
    fine = sim.evaluate(None, "online", scenario=sim.Scenario(dt=1e-4))
    assert int(np.sum(fine.success != online.success)) <= 2


def test_baseline_cannot_take_a_step_up() -> None:
    """SPEC §7: the non-adapting model survives no step up (a 5 cm one here)."""
    grid = sim.Grid(sim.Axis(60, 80, 12), sim.Axis(15_000, 60_000, 12))
    flat = sim.evaluate(None, "online", grid=grid)
    up = sim.evaluate(None, "online", grid=grid, scenario=sim.Scenario(step_height=0.05))
    assert flat.success.sum() > 5
    assert up.success.sum() == 0
