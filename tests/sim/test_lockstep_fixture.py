"""The kernel against the outcomes of the lockstep NumPy kernel it replaced, lane by lane.

``fixtures/lockstep_outcomes.npz`` holds, for every lane of the benchmark population (50 rule
sets × SPEC's default grid, t_max 100 s) in eight configurations (online/offline × flat/a
−2.5 m step at 50 s × shortcut on/off: 640,000 lanes), the lockstep kernel's discrete outcome
(success, episodes, recovery class) and its hops, recovery and distance (float32), recorded by
``python -m benchmarks.outcomes record`` at the last commit of that kernel. The suite checks
every lane of the online configurations and every fourth lane of the offline ones (each rule
set from every angle of the grid and every fourth stiffness: 400,000 lanes in all, offline
lanes being ten times the work); ``python -m benchmarks.outcomes compare`` checks all 640,000
(about two minutes on two cores).

The two kernels do the same IEEE operations in the same order for each lane — the RK4 stages,
the Hermite event location, the flights, the learners — and NumPy's sin and cos agree with the
C library's on this platform, so no lane differs: :data:`EXPLAINED` (the lanes allowed to
differ, each with the reason) is empty, and hops, recovery and distance agree to the last bit
of their float32 record. A platform whose libm rounds a sine differently in the last bit could
see a handful of lanes near a threshold part; they would have to be listed here with that
reason (the agreement must stay ≥ 99.9% of lanes per configuration, and per rule set within
0.13 percentage points of success).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from benchmarks.outcomes import CONFIGS, FIELDS, LANES, Config, differing, load, run_config
from benchmarks.outcomes import success_rate_change as rate_change

FIXTURE = Path(__file__).with_name("fixtures") / "lockstep_outcomes.npz"

#: Lanes whose discrete outcome may differ from the fixture, per configuration: {lane: reason}.
EXPLAINED: dict[str, dict[int, str]] = {}

#: The lanes the suite checks, per mode (see the module docstring).
CHECKED = {"online": slice(None), "offline": slice(None, None, 4)}


@pytest.fixture(scope="module")
def recorded() -> dict[str, dict[str, np.ndarray]]:
    return load(FIXTURE)


@pytest.mark.slow
@pytest.mark.parametrize("config", CONFIGS, ids=[c.key for c in CONFIGS])
def test_outcomes_equal_the_lockstep_kernels(
    config: Config, recorded: dict[str, dict[str, np.ndarray]]
) -> None:
    checked = CHECKED[config.mode]
    assert recorded[config.key]["success"].size == LANES
    old = {name: values[checked] for name, values in recorded[config.key].items()}
    new = run_config(config, checked)
    lanes = old["success"].size
    assert new["success"].size == lanes
    diff = differing(old, new)
    explained = EXPLAINED.get(config.key, {})
    differ = np.arange(LANES)[checked][diff]  # lane numbers, as EXPLAINED has them
    unexplained = sorted(set(differ.tolist()) - set(explained))
    assert not unexplained, f"{len(unexplained)} lanes differ unexplained: {unexplained[:20]}"
    assert diff.size <= 0.001 * lanes
    assert np.abs(rate_change(old["success"], new["success"])).max() <= 0.13
    same = np.setdiff1d(np.arange(lanes), diff)
    for name in FIELDS:
        np.testing.assert_array_equal(new[name][same], old[name][same], err_msg=name)


def test_the_fixture_covers_what_it_claims(recorded: dict[str, dict[str, np.ndarray]]) -> None:
    """Every configuration has survivors and failures, offline recoveries after learning, and
    the shortcut skips strides (fewer hops), so the check above compares real work."""
    for config in CONFIGS:
        lanes = recorded[config.key]
        assert 0 < lanes["success"].mean() < 1, config.key
        if config.mode == "offline":
            assert (lanes["success"] & (lanes["rclass"] > 0)).any(), config.key
    for mode in ("online", "offline"):
        on, off = recorded[f"{mode}-flat-on"], recorded[f"{mode}-flat-off"]
        assert on["hops"].sum() < off["hops"].sum()
