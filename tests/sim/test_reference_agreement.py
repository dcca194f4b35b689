"""The vectorized kernel against the plain-Python reference (``reference.py``), lane by lane.

The reference is written from docs/MODEL.md alone (§1 model, §3 rules, §4 learners) and has no
periodic shortcut, so every case is run through the kernel with ``shortcut`` True and False.

Tolerances: success and episodes exact; offline recovery exact, online recovery to 1e-6 s;
final α and k to 1e-6 relative; distance to 1e-6 m. Two edge cases found while writing these
tests (and since fixed in the kernel) have their own tests below:

* a survivor whose ``t_max`` falls inside a stance: x at ``t_max`` itself, not at the end of the
  RK4 step that crosses it;
* a stance shorter than one RK4 step (α within ~0.1° of 90°): the liftoff is where l returns to
  l0, not the touchdown instant where l = l0 holds trivially.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cache

import numpy as np
import pytest
import reference as ref

import sim
from sim.genome import BINARY_GENES, REAL_GENES

DT = sim.Scenario().dt
RULES = sim.Rules(max_episodes=4)

#: Hand-picked rule sets (genes 1–10), plus a few random valid ones below.
HAND_PICKED: dict[str, tuple[float, ...]] = {
    # the paper's offline finding: α increases with the distance, decreases by a fixed amount
    "offline-like": (1, 0, 1, 0.30, 0.20, 1, 0, 1, 0.30, 0.20),
    # the paper's online finding: α moves against the change in KE, by amounts proportional to it
    "online-like": (0, 0, 0, 0.10, 0.42, 0, 0, 0, 0.05, 0.05),
    # mixed modes, contrasting rise and fall amounts
    "mixed": (1, 1, 0, 0.60, 0.15, 0, 0, 1, 0.80, 0.35),
    # the smallest possible fixed steps, decreasing
    "tiny-fixed": (0, 1, 1, 0.01, 0.01, 0, 1, 1, 0.01, 0.01),
}


def _random_genomes(n: int, seed: int) -> dict[str, tuple[float, ...]]:
    """``n`` valid genomes from a seeded Generator: binary genes 0/1, real genes in [0.01, 0.99]."""
    rng = np.random.default_rng(seed)
    out: dict[str, tuple[float, ...]] = {}
    for i in range(n):
        genes = [0.0] * 10
        for j in BINARY_GENES:
            genes[j] = float(rng.integers(0, 2))
        for j in REAL_GENES:
            genes[j] = float(rng.uniform(0.01, 0.99))
        out[f"random-{i}"] = tuple(genes)
    return out


GENOMES: dict[str, tuple[float, ...]] = {**HAND_PICKED, **_random_genomes(3, seed=20190601)}

#: Starts (α0 in degrees, k0 in N/m): inside the baseline's stable 'J' band and around it, and
#: unstable ones (fall on the ground, at liftoff, at an apex, at once at 90°).
STARTS: tuple[tuple[float, float], ...] = (
    (69.0, 26000.0),  # the paper's step experiment start, in the J band
    (68.0, 20000.0),
    (70.5, 24000.0),
    (71.0, 33000.0),
    (72.0, 40000.0),
    (70.0, 30000.0),
    (60.0, 20000.0),
    (45.0, 10000.0),
    (30.0, 60000.0),
    (80.0, 50000.0),
    (90.0, 30000.0),
)

SCENARIOS: dict[str, sim.Scenario] = {
    "flat": sim.Scenario(t_max=10.0),
    "step": sim.Scenario(t_max=10.0, step_height=-0.5, step_time=5.0),
}


@cache
def reference_lane(
    genome: tuple[float, ...], alpha0: float, k0: float, mode: str, adapt: str, scenario: str
) -> ref.Lane:
    """The reference outcome of one lane (cached: it is shared by both shortcut settings)."""
    sc = SCENARIOS[scenario]
    return ref.lane(genome, alpha0, k0, mode, adapt=adapt, rules=RULES, scenario=sc)


@dataclass(frozen=True)
class KernelLanes:
    """The kernel's outcome for every (genome, start) lane, genome-major, and the lane keys."""

    keys: list[tuple[str, float, float]]
    out: sim.Outcome


@cache
def kernel_lanes(mode: str, adapt: str, scenario: str, shortcut: bool) -> KernelLanes:
    """All GENOMES × STARTS lanes in one kernel call."""
    names = list(GENOMES)
    genes = np.array([GENOMES[n] for n in names], dtype=float)
    keys = [(n, a, k) for n in names for (a, k) in STARTS]
    g_idx = np.repeat(np.arange(len(names)), len(STARTS))
    alpha0 = np.array([a for _, a, _ in keys])
    k0 = np.array([k for _, _, k in keys])
    sc = dataclasses.replace(SCENARIOS[scenario], shortcut=shortcut)
    problem = sim.make_problem(mode, scenario=sc, adapt=adapt, rules=RULES)
    return KernelLanes(keys, sim.evaluate_lanes(genes, g_idx, alpha0, k0, problem))


def mismatches(ker: sim.Outcome, i: int, exp: ref.Lane, mode: str) -> list[str]:
    """What differs between kernel lane ``i`` and the reference lane ``exp`` (empty if none)."""
    bad: list[str] = []

    def check(name: str, got: float, want: float, ok: bool) -> None:
        if not ok:
            bad.append(f"{name}: kernel {got!r} vs reference {want!r}")

    check("success", bool(ker.success[i]), exp.success, bool(ker.success[i]) == exp.success)
    check("episodes", int(ker.episodes[i]), exp.episodes, int(ker.episodes[i]) == exp.episodes)
    rec = float(ker.recovery[i])
    rec_ok = rec == exp.recovery if mode == "offline" else abs(rec - exp.recovery) <= 1e-6
    check("recovery", rec, exp.recovery, rec_ok)
    for name, got, want in (("alpha", ker.alpha[i], exp.alpha), ("k", ker.k[i], exp.k)):
        ok = math.isclose(float(got), want, rel_tol=1e-6, abs_tol=1e-9)
        check(name, float(got), want, ok)
    # A survivor caught in stance at t_max: see test_distance_at_t_max_inside_a_stance.
    tol = 1e-6
    dist = float(ker.distance[i])
    check("distance", dist, exp.distance, abs(dist - exp.distance) <= tol)
    return bad


CASES = [
    pytest.param(mode, "both", scenario, shortcut, id=f"{mode}-both-{scenario}-shortcut={shortcut}")
    for mode in ("offline", "online")
    for scenario in SCENARIOS
    for shortcut in (True, False)
] + [
    pytest.param(mode, adapt, "flat", shortcut, id=f"{mode}-{adapt}-flat-shortcut={shortcut}")
    for mode in ("offline", "online")
    for adapt in ("angle", "stiffness", "none")
    for shortcut in (True, False)
]


@pytest.mark.parametrize(("mode", "adapt", "scenario", "shortcut"), CASES)
def test_kernel_matches_reference(mode: str, adapt: str, scenario: str, shortcut: bool) -> None:
    """Every lane of GENOMES × STARTS agrees with the reference."""
    lanes = kernel_lanes(mode, adapt, scenario, shortcut)
    report: list[str] = []
    for i, (name, a0, k0) in enumerate(lanes.keys):
        exp = reference_lane(GENOMES[name], a0, k0, mode, adapt, scenario)
        bad = mismatches(lanes.out, i, exp, mode)
        if bad:
            report.append(f"{name} from α0={a0}, k0={k0} [{exp.cause}]: " + "; ".join(bad))
    assert not report, f"{len(report)} lane(s) disagree:\n" + "\n".join(report)


def test_cases_cover_every_outcome() -> None:
    """The table is not trivial: it has survivors and falls of every kind, in both modes."""
    for mode in ("offline", "online"):
        causes = {
            reference_lane(g, a, k, mode, "both", sc).cause
            for g in GENOMES.values()
            for a, k in STARTS
            for sc in SCENARIOS
        }
        assert {"flight", "ground", "liftoff", "height", "range"} <= causes, (mode, causes)
    online = [reference_lane(g, a, k, "online", "both", "step") for g in GENOMES.values()
              for a, k in STARTS]  # fmt: skip
    assert any(lane.success and lane.recovery > 5.0 for lane in online)  # learns after the step
    offline = [reference_lane(g, a, k, "offline", "both", "flat") for g in GENOMES.values()
               for a, k in STARTS]  # fmt: skip
    assert any(lane.success and lane.recovery > 0 for lane in offline)  # learns to survive


def test_shortcut_is_exercised() -> None:
    """The shortcut=True runs above do skip strides (fewer stance phases integrated), so the
    table checks the skip against the reference rather than two identical code paths."""
    for mode, adapt, scenario in (("online", "none", "flat"), ("offline", "both", "step")):
        skipped = kernel_lanes(mode, adapt, scenario, True).out.hops.sum()
        full = kernel_lanes(mode, adapt, scenario, False).out.hops.sum()
        assert skipped < full, (mode, adapt, scenario)


def test_grid_metrics_match_reference() -> None:
    """success_rate and mean_recovery of a tiny 2 × 3 grid, from reference lanes, angle-major."""
    grid = sim.Grid(sim.Axis(68.0, 90.0, 2), sim.Axis(20000.0, 30000.0, 3))
    genome = GENOMES["offline-like"]
    sc = SCENARIOS["flat"]
    for mode in ("offline", "online"):
        ev = sim.evaluate(np.array(genome), mode, grid=grid, scenario=sc, rules=RULES)
        lanes = [
            [ref.lane(genome, a, k, mode, rules=RULES, scenario=sc) for k in (2e4, 2.5e4, 3e4)]
            for a in (68.0, 90.0)
        ]
        success = np.array([[lane.success for lane in row] for row in lanes])
        recovery = np.array([[lane.recovery for lane in row] for row in lanes])
        np.testing.assert_array_equal(ev.success[0], success)
        np.testing.assert_allclose(ev.recovery[0], recovery, rtol=0, atol=1e-6)
        assert ev.success_rate[0] == pytest.approx(100.0 * success.mean())
        assert ev.mean_recovery[0] == pytest.approx(recovery.mean(), abs=1e-6)
        assert not success[1].any()  # the 90° row falls at once and never learns out of it here


# --------------------------------------------------------------------------------------------
# Terrain: the ground in force at a flight's apex
# --------------------------------------------------------------------------------------------


def _apexes(alpha0: float, k0: float, t_max: float) -> list[tuple[float, float]]:
    """(t, x) of the baseline's apexes after the start, from the reference."""
    log: list[tuple[str, float, ref.State]] = []
    ref.run(alpha0, k0, scenario=sim.Scenario(t_max=t_max), log=log)
    return [(t, s[0]) for kind, t, s in log if kind == "apex" and t > 0]


@pytest.mark.parametrize("shortcut", [True, False])
def test_step_up_is_seen_from_the_first_apex_at_or_after_step_time(shortcut: bool) -> None:
    """A 0.3 m step up makes the baseline fall (fall 3) at the first apex with t >= step_time."""
    alpha0, k0 = 69.0, 26000.0
    apexes = _apexes(alpha0, k0, t_max=4.0)
    t5, x5 = apexes[4]
    _, x6 = apexes[5]
    for step_time, x_fall in ((t5 - 1e-9, x5), (t5 + 1e-9, x6)):
        sc = sim.Scenario(t_max=4.0, step_height=0.3, step_time=step_time, shortcut=shortcut)
        exp = ref.lane(sim.genome.BASELINE, alpha0, k0, "online", adapt="none", scenario=sc)
        assert exp.cause == "height"
        assert exp.distance == pytest.approx(x_fall, abs=1e-12)
        out = sim.evaluate_lanes(
            sim.genome.BASELINE, np.array([0]), np.array([alpha0]), np.array([k0]),
            sim.make_problem("online", scenario=sc, adapt="none"),
        )  # fmt: skip
        assert not out.success[0]
        assert out.distance[0] == pytest.approx(x_fall, abs=1e-6), step_time


# --------------------------------------------------------------------------------------------
# Checks on the oracle itself
# --------------------------------------------------------------------------------------------


def test_reference_conserves_energy_and_locates_liftoff() -> None:
    """RK4 stance keeps the mechanical energy to ~1e-9, and liftoff is at l = l0 to 1e-12."""
    body = sim.Body()
    alpha, k = 69.0, 26000.0
    log: list[tuple[str, float, ref.State]] = []
    ref.run(alpha, k, scenario=sim.Scenario(t_max=3.0), log=log)

    def energy(s: ref.State) -> float:
        """Kinetic + potential energy; the spring is at rest length at touchdown and liftoff."""
        _, y, vx, vy = s
        return 0.5 * body.mass * (vx * vx + vy * vy) + body.mass * body.gravity * y

    e0 = energy((0.0, body.start_height, body.start_speed, 0.0))
    touchdown = [e for e in log if e[0] == "touchdown"]
    liftoff = [e for e in log if e[0] == "liftoff"]
    assert len(liftoff) >= 5
    for (_, _, td), (_, _, lo) in zip(touchdown, liftoff, strict=False):
        foot_x = td[0] + body.leg_length * math.cos(math.radians(alpha))
        assert math.hypot(lo[0] - foot_x, lo[1]) == pytest.approx(body.leg_length, abs=1e-12)
        assert energy(lo) == pytest.approx(e0, rel=1e-9)
    # The flight is exact: the apex height follows from the liftoff state.
    for (_, _, lo), (_, _, apex) in zip(liftoff, [e for e in log if e[0] == "apex"][1:],
                                        strict=False):  # fmt: skip
        assert apex[1] == pytest.approx(lo[1] + lo[3] ** 2 / (2 * body.gravity), abs=1e-15)


def test_reference_baseline_j_band() -> None:
    """The oracle reproduces the baseline's stable 'J' band at a few starts (t_max = 20 s)."""
    sc = sim.Scenario(t_max=20.0)
    stable = [(68.0, 20000.0)]
    unstable = [(69.0, 26000.0), (60.0, 20000.0), (45.0, 10000.0), (80.0, 50000.0)]
    for a, k in stable:
        assert ref.lane(sim.genome.BASELINE, a, k, "online", adapt="none", scenario=sc).success
    for a, k in unstable:
        lane = ref.lane(sim.genome.BASELINE, a, k, "online", adapt="none", scenario=sc)
        assert not lane.success, (a, k)


# --------------------------------------------------------------------------------------------
# Edge cases: t_max inside a stance, and a stance shorter than one RK4 step
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("shortcut", [True, False])
def test_distance_at_t_max_inside_a_stance(shortcut: bool) -> None:
    """Baseline from (68°, 20,000 N/m), t_max = 20 s: t_max falls inside a stance.

    Reference x(20 s) = 101.147880875633 m (a partial RK4 step to t_max); x at the end of the
    RK4 step that crosses t_max (at 20.000903 s) would be 101.152337376826 m.
    """
    alpha0, k0 = 68.0, 20000.0
    sc = sim.Scenario(t_max=20.0, shortcut=shortcut)
    exp = ref.lane(sim.genome.BASELINE, alpha0, k0, "online", adapt="none", scenario=sc)
    assert exp.success and exp.cause == "stance"
    out = sim.evaluate_lanes(
        sim.genome.BASELINE, np.array([0]), np.array([alpha0]), np.array([k0]),
        sim.make_problem("online", scenario=sc, adapt="none"),
    )  # fmt: skip
    assert out.success[0]
    assert out.distance[0] == pytest.approx(exp.distance, abs=1e-6)


@pytest.mark.parametrize("mode", ["offline", "online"])
def test_liftoff_inside_the_first_rk4_step(mode: str) -> None:
    """α0 = 89.95°, k0 = 9,950 N/m: touchdown at x = 0.0013931 m (t = 0.28 ms); the leg shortens
    (radial speed −vx·cos α + vy·sin α ≈ −0.0071 m/s), then swings past vertical and is back at
    l0 after 0.93 ms, still descending (vy ≈ −0.0119 m/s): fall 2 at x ≈ 0.0060649 m.

    The reference gives 0.006064922972 m (a kernel searching from the step's start would find
    the touchdown x, 0.001393101817 m). A check by hand:
    l² − l0² ≈ 25τ² − 2·0.000873·5τ − 2·(0.00273τ + 4.905τ²) = 0 gives
    τ ≈ 0.0142/15.19 ≈ 0.935 ms, x ≈ 0.001393 + 5τ ≈ 0.00607 m.
    """
    alpha0, k0 = 89.95, 9950.0
    sc = sim.Scenario(t_max=5.0)
    rules = sim.Rules(max_episodes=1)
    exp = ref.lane(sim.genome.BASELINE, alpha0, k0, mode, adapt="none", rules=rules, scenario=sc)
    assert exp.cause == "liftoff" and exp.shortest_stance < DT
    assert exp.distance == pytest.approx(0.006064923, abs=1e-8)
    out = sim.evaluate_lanes(
        sim.genome.BASELINE, np.array([0]), np.array([alpha0]), np.array([k0]),
        sim.make_problem(mode, scenario=sc, adapt="none", rules=rules),
    )  # fmt: skip
    assert not out.success[0]
    assert out.distance[0] == pytest.approx(exp.distance, abs=1e-6)
