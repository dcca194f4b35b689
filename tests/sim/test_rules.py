"""Rule sets and their updates (SPEC §3, §4), checked against numbers worked out by hand.

Genes by index (0-based here; SPEC numbers them 1–10):
0/5 direction (1 Increase, 0 Decrease), 1/6 rise mode (1 Fixed, 0 Unfixed), 2/7 fall mode,
3/8 rise amount, 4/9 fall amount. Δp = s·m, s = +1 when (Increase) == (r > 0) else −1;
m = amount·F_p (Fixed: F_α = 5°, F_k = 5,000 N/m) or amount·|r|·U_p (Unfixed: U_α = 100°,
U_k = 100,000 N/m). In every table row the branch *not* taken carries a contrasting mode and
amount, so a kernel that reads the wrong branch gives a different number.

The table goes through the kernel's own rule code (``sim.kernel.rule_updates``: the rule table
and the compiled ``sim.lane.apply_rules`` every lane uses); behaviour-level cases go through
``sim.evaluate`` / ``sim.evaluate_lanes``. Where a number cannot be worked out by hand (a kinetic
energy, an apex position) it comes from the plain-Python reference in ``reference.py``, never
from the kernel.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest
import reference as ref

import sim
from sim.genome import GenomeError, render, validate
from sim.kernel import rule_updates

# --------------------------------------------------------------------------------------------
# The update Δp, by hand
# --------------------------------------------------------------------------------------------

#: (id, genome, r, Δα in degrees, Δk in N/m)
TABLE: list[tuple[str, tuple[float, ...], float, float, float]] = [
    (
        "rise: angle Increase Fixed, stiffness Increase Unfixed",
        (1, 1, 0, 0.40, 0.90, 1, 0, 1, 0.50, 0.90),
        0.3,
        2.0,  # s = +1 (Increase, rose); Fixed 0.40·5° = 2.0°
        15000.0,  # s = +1; Unfixed 0.50·|0.3|·100,000 = 15,000 N/m
    ),
    (
        "fall: angle Increase Fixed, stiffness Decrease Unfixed",
        (1, 0, 1, 0.90, 0.40, 0, 1, 0, 0.90, 0.20),
        -0.3,
        -2.0,  # s = −1 (Increase, fell); Fixed 0.40·5° = 2.0°
        6000.0,  # s = +1 (Decrease, fell); Unfixed 0.20·|−0.3|·100,000 = 6,000 N/m
    ),
    (
        "rise: angle Decrease Unfixed, stiffness Decrease Fixed",
        (0, 0, 1, 0.10, 0.90, 0, 1, 0, 0.90, 0.30),
        0.05,
        -0.5,  # s = −1 (Decrease, rose); Unfixed 0.10·0.05·100° = 0.5°
        -4500.0,  # s = −1; Fixed 0.90·5,000 = 4,500 N/m
    ),
    (
        "fall: angle Decrease Unfixed, stiffness Increase Fixed",
        (0, 1, 0, 0.80, 0.42, 1, 0, 1, 0.70, 0.01),
        -0.5,
        21.0,  # s = +1 (Decrease, fell); Unfixed 0.42·0.5·100° = 21°
        -50.0,  # s = −1 (Increase, fell); Fixed 0.01·5,000 = 50 N/m
    ),
    (
        "r = 0, Increase: the Fixed fall step applies, the Unfixed one is zero",
        (1, 1, 1, 0.90, 0.60, 1, 1, 0, 0.90, 0.70),
        0.0,
        -3.0,  # fall branch, s = −1 (Increase, not rose); Fixed 0.60·5° = 3°
        0.0,  # fall branch, Unfixed 0.70·0·100,000 = 0
    ),
    (
        "r = 0, Decrease: the Fixed fall step applies upwards",
        (0, 0, 1, 0.90, 0.60, 0, 0, 1, 0.90, 0.30),
        0.0,
        3.0,  # fall branch, s = +1 (Decrease, not rose); Fixed 0.60·5° = 3°
        1500.0,  # s = +1; Fixed 0.30·5,000 = 1,500 N/m
    ),
    (
        "large r, Unfixed rise, opposite directions",
        (1, 0, 0, 0.99, 0.01, 0, 0, 0, 0.99, 0.01),
        2.5,
        247.5,  # s = +1; 0.99·2.5·100° = 247.5°
        -247500.0,  # s = −1; 0.99·2.5·100,000 = 247,500 N/m
    ),
    (
        "offline first episode, r = +1",
        (1, 0, 1, 0.10, 0.90, 0, 1, 0, 0.20, 0.90),
        1.0,
        10.0,  # s = +1; Unfixed 0.10·1·100° = 10°
        -1000.0,  # s = −1 (Decrease, rose); Fixed 0.20·5,000 = 1,000 N/m
    ),
    (
        "r = −1 (fell at once after a run that went somewhere)",
        (1, 0, 0, 0.50, 0.124, 1, 0, 1, 0.771, 0.611),
        -1.0,
        -12.4,  # s = −1; Unfixed 0.124·1·100° = 12.4°
        -3055.0,  # s = −1; Fixed 0.611·5,000 = 3,055 N/m
    ),
    (
        "tiny r, Unfixed",
        (1, 0, 0, 0.50, 0.90, 1, 0, 0, 0.50, 0.90),
        1e-4,
        0.005,  # 0.50·1e-4·100° = 0.005°
        5.0,  # 0.50·1e-4·100,000 = 5 N/m
    ),
]


def kernel_deltas(
    genomes: np.ndarray, r: np.ndarray, rules: sim.Rules | None = None, adapt: str = "both"
) -> tuple[np.ndarray, np.ndarray]:
    """(Δα, Δk) the kernel applies to each genome (n, 10) for its signal r (n,)."""
    return rule_updates(validate(genomes), r, sim.make_problem("online", rules=rules, adapt=adapt))


@pytest.mark.parametrize(
    ("genome", "r", "d_alpha", "d_k"), [pytest.param(*row[1:], id=row[0]) for row in TABLE]
)
def test_rule_deltas_by_hand(
    genome: tuple[float, ...], r: float, d_alpha: float, d_k: float
) -> None:
    """One row of the table through the kernel's rule code with the default scales."""
    da, dk = kernel_deltas(np.array([genome], dtype=float), np.array([r]))
    assert da.shape == (1,) and dk.shape == (1,)
    assert da[0] == pytest.approx(d_alpha, rel=1e-12, abs=1e-12)
    assert dk[0] == pytest.approx(d_k, rel=1e-12, abs=1e-9)
    # The oracle's own update agrees with the hand numbers too.
    assert ref.parameter_delta(genome[0:5], r, 5.0, 100.0) == pytest.approx(d_alpha, abs=1e-12)
    assert ref.parameter_delta(genome[5:10], r, 5000.0, 1e5) == pytest.approx(d_k, abs=1e-9)


def test_rule_deltas_whole_table_at_once() -> None:
    """All rows in one call: each row's signal r drives only its own genome."""
    genomes = np.array([row[1] for row in TABLE], dtype=float)
    r = np.array([row[2] for row in TABLE])
    da, dk = kernel_deltas(genomes, r)
    np.testing.assert_allclose(da, [row[3] for row in TABLE], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dk, [row[4] for row in TABLE], rtol=1e-12, atol=1e-9)


def test_rule_deltas_use_the_rules_scales() -> None:
    """F_α, F_k, U_α, U_k come from sim.Rules (here 2°, 1,000 N/m, 10°, 10,000 N/m)."""
    rules = sim.Rules(
        fixed_step_angle=2.0, fixed_step_stiffness=1000.0, gain_angle=10.0, gain_stiffness=1e4
    )
    genome = np.array([[1, 1, 0, 0.5, 0.5, 1, 0, 1, 0.5, 0.5]] * 2, dtype=float)
    da, dk = kernel_deltas(genome, np.array([0.2, -0.2]), rules)
    # r = +0.2: α Fixed 0.5·2° = +1°; k Unfixed 0.5·0.2·10,000 = +1,000 N/m
    # r = −0.2: α Unfixed 0.5·0.2·10° = 1°, s = −1; k Fixed 0.5·1,000 = 500 N/m, s = −1
    np.testing.assert_allclose(da, [1.0, -1.0], rtol=1e-12)
    np.testing.assert_allclose(dk, [1000.0, -500.0], rtol=1e-12)


def test_parameter_delta_one_parameter() -> None:
    """Five genes per lane with explicit scales (F = 4, U = 20), the same for α and k."""
    genes = np.array(
        [
            [1, 1, 0, 0.3, 0.7],  # r = +0.5: Fixed 0.3·4 = +1.2
            [1, 1, 0, 0.3, 0.7],  # r = −0.5: Unfixed 0.7·0.5·20 = 7, s = −1 → −7
            [0, 0, 1, 0.3, 0.7],  # r = +0.5: Unfixed 0.3·0.5·20 = 3, s = −1 → −3
            [0, 0, 1, 0.3, 0.7],  # r = −0.5: Fixed 0.7·4 = 2.8, s = +1 → +2.8
            [0, 0, 0, 0.3, 0.7],  # r = 0: fall Unfixed → 0
        ],
        dtype=float,
    )
    r = np.array([0.5, -0.5, 0.5, -0.5, 0.0])
    rules = sim.Rules(
        fixed_step_angle=4.0, fixed_step_stiffness=4.0, gain_angle=20.0, gain_stiffness=20.0
    )
    da, dk = kernel_deltas(np.hstack([genes, genes]), r, rules)
    np.testing.assert_allclose(da, [1.2, -7.0, -3.0, 2.8, 0.0], rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(dk, da)


@pytest.mark.parametrize(("adapt", "moves"), [("angle", (True, False)),
                                              ("stiffness", (False, True)),
                                              ("none", (False, False))])  # fmt: skip
def test_rule_deltas_only_for_the_adapted_parameters(adapt: str, moves: tuple[bool, bool]) -> None:
    """A parameter that does not adapt gets Δp = 0, whatever its genes and r."""
    genomes = np.array([row[1] for row in TABLE], dtype=float)
    r = np.array([row[2] for row in TABLE])
    da, dk = kernel_deltas(genomes, r, adapt=adapt)
    for got, row, move in ((da, 3, moves[0]), (dk, 4, moves[1])):
        expected = [t[row] for t in TABLE] if move else [0.0] * len(TABLE)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-9)


# --------------------------------------------------------------------------------------------
# Behaviour through the kernel
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class One:
    """One kernel lane's outcome as Python scalars."""

    success: bool
    recovery: float
    alpha: float
    k: float
    distance: float
    episodes: int


def kernel(
    genome: tuple[float, ...] | np.ndarray,
    alpha0: float,
    k0: float,
    mode: str,
    *,
    adapt: str = "both",
    scenario: sim.Scenario | None = None,
    rules: sim.Rules | None = None,
    body: sim.Body | None = None,
) -> One:
    """Run one lane through sim.evaluate on a 1 × 1 grid."""
    grid = sim.Grid(sim.Axis(alpha0, alpha0, 1), sim.Axis(k0, k0, 1))
    ev = sim.evaluate(
        np.array(genome, dtype=float), mode, grid=grid, scenario=scenario, adapt=adapt,
        rules=rules, body=body,
    )  # fmt: skip
    return One(
        bool(ev.success[0, 0, 0]), float(ev.recovery[0, 0, 0]), float(ev.alpha[0, 0, 0]),
        float(ev.k[0, 0, 0]), float(ev.distance[0, 0, 0]), int(ev.episodes[0, 0, 0]),
    )  # fmt: skip


SHORT = sim.Scenario(t_max=5.0)


def test_offline_first_failed_episode_takes_r_plus_one() -> None:
    """D_0 = 0, so after a first failed episode r = +1 (not a division by zero)."""
    genome = (1, 0, 1, 0.10, 0.90, 0, 1, 0, 0.20, 0.90)
    first = ref.run(45.0, 10000.0, scenario=SHORT)
    assert first.fell and first.distance > 0  # the reference: episode 1 fails somewhere
    got = kernel(genome, 45.0, 10000.0, "offline", scenario=SHORT, rules=sim.Rules(max_episodes=1))
    assert not got.success and got.episodes == 1 and got.recovery == 1.0
    assert got.alpha == pytest.approx(55.0, abs=1e-12)  # 45 + 0.10·1·100
    assert got.k == pytest.approx(9000.0, abs=1e-9)  # 10,000 − 0.20·5,000
    assert got.distance == pytest.approx(first.distance, abs=1e-6)
    # Episode 2 runs with the updated parameters, and from (55°, 9,000 N/m) the reference survives:
    # one failed episode before the first surviving one, no update after it.
    assert not ref.run(55.0, 9000.0, scenario=SHORT).fell
    got = kernel(genome, 45.0, 10000.0, "offline", scenario=SHORT, rules=sim.Rules(max_episodes=3))
    assert got.success and got.episodes == 2 and got.recovery == 1.0
    assert got.alpha == pytest.approx(55.0, abs=1e-12)
    assert got.k == pytest.approx(9000.0, abs=1e-9)


# Start at 90°: episode 1 falls at once, D_1 = 0 = D_0, so the "equal distance" rule comes first.
EQUAL_GENOME = (1, 1, 1, 0.80, 0.40, 1, 1, 0, 0.50, 0.30)


def test_offline_equal_distance_is_a_zero_fall() -> None:
    """D_n = D_{n−1} (here both 0): the Fixed fall step applies, the Unfixed one is zero."""
    got = kernel(EQUAL_GENOME, 90.0, 30000.0, "offline", scenario=SHORT,
                 rules=sim.Rules(max_episodes=1))  # fmt: skip
    assert not got.success and got.distance == 0.0 and got.recovery == 1.0
    # r = 0: α Increase, fall Fixed 0.40 → 90 − 0.40·5 = 88 (r = +1 would give 94)
    assert got.alpha == pytest.approx(88.0, abs=1e-12)
    # r = 0: k fall Unfixed → 30,000 + 0 (r = +1 would give 30,000 + 0.50·5,000 = 32,500)
    assert got.k == pytest.approx(30000.0, abs=1e-9)


def test_offline_episode_chain_by_hand() -> None:
    """Four episodes from (90°, 30,000 N/m), each update worked out by hand."""
    d2 = ref.run(88.0, 30000.0, scenario=SHORT)
    assert d2.fell and d2.distance > 0  # the reference: episode 2 at 88° fails somewhere
    expected = {
        # episode 1 at (90, 30000): D_1 = 0 = D_0 → r = 0 → α 90 − 2 = 88, k + 0
        1: (88.0, 30000.0, 0.0),
        # episode 2 at (88, 30000): D_2 > 0, D_1 = 0 → r = +1 → α 88 + 0.80·5 = 92,
        #   k 30,000 + 0.50·5,000 = 32,500
        2: (92.0, 32500.0, d2.distance),
        # episode 3 at (92, 32500): out of range, D_3 = 0 → r = (0 − D_2)/D_2 = −1 →
        #   α 92 − 0.40·5 = 90, k 32,500 − 0.30·1·100,000 = 2,500
        3: (90.0, 2500.0, 0.0),
        # episode 4 at (90, 2500): D_4 = 0 = D_3 → r = 0 → α 90 − 2 = 88, k + 0
        4: (88.0, 2500.0, 0.0),
    }
    for n, (alpha, k, distance) in expected.items():
        got = kernel(EQUAL_GENOME, 90.0, 30000.0, "offline", scenario=SHORT,
                     rules=sim.Rules(max_episodes=n))  # fmt: skip
        assert not got.success and got.episodes == n and got.recovery == float(n), n
        assert got.alpha == pytest.approx(alpha, abs=1e-9), n
        assert got.k == pytest.approx(k, abs=1e-6), n
        assert got.distance == pytest.approx(distance, abs=1e-6), n


def test_offline_stiffness_only_keeps_stepping_on_equal_distances() -> None:
    """adapt = stiffness from 90°: every episode falls at once (D = 0 = previous D), r = 0."""
    genome = (1, 0, 0, 0.9, 0.9, 1, 1, 1, 0.9, 0.5)
    got = kernel(genome, 90.0, 30000.0, "offline", adapt="stiffness", scenario=SHORT,
                 rules=sim.Rules(max_episodes=3))  # fmt: skip
    assert got.alpha == 90.0  # not adapted
    assert got.k == pytest.approx(22500.0, abs=1e-9)  # 30,000 − 3·(0.5·5,000)
    assert (got.success, got.recovery, got.episodes, got.distance) == (False, 3.0, 3, 0.0)


def test_offline_unfixed_fall_never_leaves_90_degrees() -> None:
    """With Unfixed fall steps, r = 0 changes nothing: the 90° start stays stuck."""
    genome = (1, 1, 0, 0.9, 0.9, 1, 1, 0, 0.9, 0.9)
    got = kernel(genome, 90.0, 30000.0, "offline", scenario=SHORT, rules=sim.Rules(max_episodes=5))
    assert (got.success, got.recovery, got.episodes, got.distance) == (False, 5.0, 5, 0.0)
    assert (got.alpha, got.k) == (90.0, 30000.0)


@pytest.mark.parametrize("mode", ["offline", "online"])
@pytest.mark.parametrize(
    ("alpha0", "k0"),
    [(90.0, 30000.0), (0.0, 30000.0), (-5.0, 30000.0), (95.0, 30000.0), (70.0, 0.0),
     (70.0, -100.0)],
)  # fmt: skip
def test_out_of_range_start_falls_at_once(mode: str, alpha0: float, k0: float) -> None:
    """Fall 4 applies at the start apex: α ∉ (0°, 90°) or k <= 0 falls at x = 0."""
    rules = sim.Rules(max_episodes=3)
    out = sim.evaluate_lanes(
        sim.genome.BASELINE, np.array([0]), np.array([alpha0]), np.array([k0]),
        sim.make_problem(mode, scenario=SHORT, adapt="none", rules=rules),
    )  # fmt: skip
    assert not out.success[0]
    assert out.distance[0] == 0.0
    assert out.recovery[0] == (3.0 if mode == "offline" else SHORT.t_max)
    assert out.hops[0] == 0


@pytest.mark.parametrize("mode", ["offline", "online"])
def test_valid_start_near_90_does_not_fall_at_once(mode: str) -> None:
    """89° is a valid angle: the run gets off the start apex (distance > 0)."""
    got = kernel(sim.genome.BASELINE, 89.0, 30000.0, mode, adapt="none", scenario=SHORT)
    assert got.distance > 0.0


@pytest.mark.parametrize(("alpha0", "falls"), [(70.0, True), (64.0, False)])
def test_start_too_low_for_the_leg_falls_at_once(alpha0: float, falls: bool) -> None:
    """Fall 3 at the start apex: start height 0.9 m <= l0·sin α (sin 70° = 0.9397 falls;
    sin 64° = 0.8988 does not)."""
    body = sim.Body(start_height=0.9)
    got = kernel(sim.genome.BASELINE, alpha0, 20000.0, "online", adapt="none", scenario=SHORT,
                 body=body)  # fmt: skip
    if falls:
        assert not got.success and got.distance == 0.0
    else:
        assert got.distance > 0.0


# ---- online ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Apex:
    """The first apex after the start, from the reference: time, x, height and the KE signal."""

    t: float
    x: float
    y: float
    r: float
    next_touchdown: float


def first_apex(alpha0: float, k0: float) -> Apex:
    """The baseline's first apex after the start and its signal r = (KE_1 − KE_0)/KE_0."""
    log: list[tuple[str, float, ref.State]] = []
    ref.run(alpha0, k0, scenario=sim.Scenario(t_max=2.0), log=log)
    apexes = [(t, s) for kind, t, s in log if kind == "apex"]
    touchdowns = [t for kind, t, _ in log if kind == "touchdown"]
    (_, s0), (t1, s1) = apexes[0], apexes[1]
    ke0, ke1 = 0.5 * 80.0 * s0[2] ** 2, 0.5 * 80.0 * s1[2] ** 2
    return Apex(t1, s1[0], s1[1], (ke1 - ke0) / ke0, touchdowns[1])


@pytest.mark.parametrize(
    ("genome", "expected_alpha"),
    [
        # Decrease, fall Unfixed 0.99: s = +1 → α = 45 + 0.99·|r|·100 > 90
        ((0, 1, 0, 0.50, 0.99, 0, 0, 0, 0.5, 0.5), lambda r: 45.0 + 0.99 * abs(r) * 100.0),
        # Increase, fall Unfixed 0.99: s = −1 → α = 45 − 0.99·|r|·100 < 0
        ((1, 1, 0, 0.50, 0.99, 0, 0, 0, 0.5, 0.5), lambda r: 45.0 - 0.99 * abs(r) * 100.0),
    ],
    ids=["past-90", "below-0"],
)
def test_online_update_out_of_range_falls_at_that_apex(
    genome: tuple[float, ...], expected_alpha: Callable[[float], float]
) -> None:
    """From (45°, 10,000 N/m) KE falls by ~88% by the first apex; the update leaves (0°, 90°)."""
    apex = first_apex(45.0, 10000.0)
    assert apex.r < -0.5
    alpha = expected_alpha(apex.r)
    assert not 0.0 < alpha < 90.0
    got = kernel(genome, 45.0, 10000.0, "online", adapt="angle", scenario=SHORT)
    assert not got.success and got.recovery == SHORT.t_max
    assert got.alpha == pytest.approx(alpha, rel=1e-9)
    assert got.k == 10000.0
    assert got.distance == pytest.approx(apex.x, abs=1e-6)
    # The same apex after t_max does not count: the run survives, unchanged.
    before = sim.Scenario(t_max=apex.t - 1e-6)
    got = kernel(genome, 45.0, 10000.0, "online", adapt="angle", scenario=before)
    assert got.success and got.recovery == 0.0 and got.alpha == 45.0


def test_online_checks_the_new_angle_for_leg_placement() -> None:
    """Fall 3 is checked after the update: from (68°, 20,000 N/m) KE rises by ~3.5% at apex 1,
    α becomes 68 + 0.99·5 = 72.95°, and the apex height is below l0·sin 72.95° = 0.95605 m."""
    apex = first_apex(68.0, 20000.0)
    assert apex.r > 0.01
    assert math.sin(math.radians(68.0)) < apex.y <= math.sin(math.radians(72.95))
    genome = (1, 1, 1, 0.99, 0.50, 0, 0, 0, 0.5, 0.5)
    got = kernel(genome, 68.0, 20000.0, "online", adapt="angle", scenario=SHORT)
    assert not got.success
    assert got.alpha == pytest.approx(72.95, abs=1e-12)
    assert got.distance == pytest.approx(apex.x, abs=1e-6)


#: Increase α, Fixed steps both ways (rise +0.20·5 = +1°, fall −0.40·5 = −2°); Decrease k, rise
#: Fixed 0.60 (−3,000 N/m), fall Unfixed 0.50 (+0.50·|r|·100,000).
THRESHOLD_GENOME = (1, 1, 1, 0.20, 0.40, 0, 1, 0, 0.60, 0.50)
#: After the first apex and before the next touchdown for the three starts below.
AFTER_FIRST_APEX = sim.Scenario(t_max=0.42)


@pytest.mark.parametrize(("alpha0", "k0"), [(69.0, 26000.0), (70.0, 30000.0), (68.0, 20000.0)])
def test_online_threshold_default(alpha0: float, k0: float) -> None:
    """Parameters change only when |r| > 0.01; recovery is the time of that apex."""
    apex = first_apex(alpha0, k0)
    assert apex.t < AFTER_FIRST_APEX.t_max < apex.next_touchdown
    got = kernel(THRESHOLD_GENOME, alpha0, k0, "online", scenario=AFTER_FIRST_APEX)
    assert got.success
    if abs(apex.r) <= 0.01:  # (69, 26000): |r| ≈ 0.0086
        assert (got.alpha, got.k, got.recovery) == (alpha0, k0, 0.0)
    elif apex.r > 0:  # (68, 20000): r ≈ +0.035 → α + 1, k − 3,000
        assert got.alpha == pytest.approx(alpha0 + 1.0, abs=1e-12)
        assert got.k == pytest.approx(k0 - 3000.0, abs=1e-9)
        assert got.recovery == pytest.approx(apex.t, abs=1e-9)
    else:  # (70, 30000): r ≈ −0.018 → α − 2, k + 0.50·|r|·100,000
        assert got.alpha == pytest.approx(alpha0 - 2.0, abs=1e-12)
        assert got.k == pytest.approx(k0 + 50000.0 * abs(apex.r), rel=1e-9)
        assert got.recovery == pytest.approx(apex.t, abs=1e-9)


def test_online_threshold_cases_are_the_intended_ones() -> None:
    """The starts above do cover |r| below 0.01, a rise above it and a fall below −0.01."""
    assert abs(first_apex(69.0, 26000.0).r) < 0.01
    assert first_apex(68.0, 20000.0).r > 0.01
    assert first_apex(70.0, 30000.0).r < -0.01


@pytest.mark.parametrize(("factor", "changes"), [(1.0 + 1e-9, False), (1.0 - 1e-9, True)])
def test_online_threshold_is_strict(factor: float, changes: bool) -> None:
    """A threshold just above |r| blocks the update, just below lets it through."""
    apex = first_apex(68.0, 20000.0)
    rules = sim.Rules(threshold=abs(apex.r) * factor)
    got = kernel(THRESHOLD_GENOME, 68.0, 20000.0, "online", scenario=AFTER_FIRST_APEX, rules=rules)
    assert (got.alpha != 68.0) is changes
    assert (got.recovery == pytest.approx(apex.t, abs=1e-9)) is changes


def test_online_no_learning_at_the_start_apex() -> None:
    """Even with threshold 0, nothing changes before the first apex after the start."""
    rules = sim.Rules(threshold=0.0)
    got = kernel(THRESHOLD_GENOME, 68.0, 20000.0, "online", scenario=sim.Scenario(t_max=0.3),
                 rules=rules)  # fmt: skip
    assert (got.success, got.alpha, got.k, got.recovery) == (True, 68.0, 20000.0, 0.0)


def test_online_adapt_none_never_changes() -> None:
    """The baseline (adapt = none) keeps α, k and has recovery 0 when it survives."""
    got = kernel(THRESHOLD_GENOME, 68.0, 20000.0, "online", adapt="none", scenario=SHORT)
    assert (got.success, got.alpha, got.k, got.recovery) == (True, 68.0, 20000.0, 0.0)


# --------------------------------------------------------------------------------------------
# Validation and rendering
# --------------------------------------------------------------------------------------------

VALID = [0, 0, 0, 0.10, 0.42, 1, 1, 0, 0.50, 0.05]


def _with(gene: int, value: float) -> list[float]:
    """VALID with SPEC gene number ``gene`` (1–10) set to ``value``."""
    genome = [float(v) for v in VALID]
    genome[gene - 1] = value
    return genome


def test_validate_accepts_valid_and_boundaries() -> None:
    """A valid genome passes unchanged (as shape (1, 10)); 0.01 and 0.99 are allowed amounts."""
    out = validate(VALID)
    assert out.shape == (1, 10)
    np.testing.assert_array_equal(out[0], VALID)
    edge = [1, 1, 1, 0.01, 0.99, 0, 0, 0, 0.99, 0.01]
    np.testing.assert_array_equal(validate(np.array([edge, VALID])), [edge, VALID])


@pytest.mark.parametrize("shape", [(9,), (11,), (0,), (2, 9), (2, 5, 2)])
def test_validate_rejects_wrong_length(shape: tuple[int, ...]) -> None:
    """Not ten genes per genome."""
    with pytest.raises(GenomeError):
        validate(np.full(shape, 0.5))


@pytest.mark.parametrize("gene", [1, 2, 3, 6, 7, 8])
@pytest.mark.parametrize("value", [0.5, 2.0, -1.0])
def test_validate_rejects_non_binary(gene: int, value: float) -> None:
    """Genes 1, 2, 3, 6, 7, 8 are 0 or 1; the message names the gene."""
    with pytest.raises(GenomeError, match=rf"\bgene {gene}\b"):
        validate(_with(gene, value))


@pytest.mark.parametrize("gene", [4, 5, 9, 10])
@pytest.mark.parametrize("value", [0.0, 0.009, 0.991, 1.0, -0.5])
def test_validate_rejects_amounts_out_of_range(gene: int, value: float) -> None:
    """Genes 4, 5, 9, 10 are in [0.01, 0.99]; the message names the gene."""
    with pytest.raises(GenomeError, match=rf"\bgene {gene}\b"):
        validate(_with(gene, value))


def test_validate_names_the_gene_in_a_later_row() -> None:
    """In a population, the bad gene of the second genome is the one reported."""
    with pytest.raises(GenomeError, match=r"\bgene 9\b"):
        validate([VALID, _with(9, 1.5)])


@pytest.mark.parametrize("value", [math.nan, math.inf])
@pytest.mark.parametrize("gene", [1, 4, 10])
def test_validate_rejects_non_finite(gene: int, value: float) -> None:
    """NaN and infinity are rejected in any gene."""
    with pytest.raises(GenomeError):
        validate(_with(gene, value))


@pytest.mark.parametrize("gene", [1, 4, 10])
def test_validate_nan_message_names_the_gene(gene: int) -> None:
    """The message names the gene, NaN included."""
    with pytest.raises(GenomeError, match=rf"\bgene {gene}\b"):
        validate(_with(gene, math.nan))


def test_validate_rejects_non_numbers() -> None:
    """Text that is not a number is a GenomeError, not a bare ValueError/TypeError."""
    with pytest.raises(GenomeError):
        validate(["a"] * 10)


def test_render() -> None:
    """The readable form of a rule set."""
    assert render(np.array(VALID, dtype=float)) == (
        "angle: Decrease, rise Unfixed 0.10, fall Unfixed 0.42; "
        "stiffness: Increase, rise Fixed 0.50, fall Unfixed 0.05"
    )
    assert render(np.array([1, 1, 1, 0.99, 0.01, 0, 0, 1, 0.25, 0.75], dtype=float)) == (
        "angle: Increase, rise Fixed 0.99, fall Fixed 0.01; "
        "stiffness: Decrease, rise Unfixed 0.25, fall Fixed 0.75"
    )


def test_parse_round_trip() -> None:
    """parse reads ten comma-separated numbers and validates them."""
    np.testing.assert_array_equal(sim.genome.parse("0,0,0,0.1,0.42,1,1,0,0.5,0.05"), VALID)
    with pytest.raises(GenomeError):
        sim.genome.parse("0,0,0,0.1,0.42,1,1,0,0.5")
    with pytest.raises(GenomeError, match=r"\bgene 2\b"):
        sim.genome.parse("0,0.5,0,0.1,0.42,1,1,0,0.5,0.05")
