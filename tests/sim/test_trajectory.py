"""sim.trace's recording: every event kept, the stance path bounded and evenly thinned."""

from __future__ import annotations

import numpy as np

import sim
from sim.kernel import record_lane

STABLE_START = (69.23, 26_000.0)  # inside the baseline's J curve


def _record(points: int) -> tuple[np.ndarray, np.ndarray]:
    problem = sim.make_problem(
        "online", adapt="none", scenario=sim.Scenario(t_max=10.0, dt=1e-4, shortcut=False)
    )
    genes = sim.genome.BASELINE[None, :]
    _, events, path, happened = record_lane(genes, *STABLE_START, problem, 100_000, points)
    assert happened == len(events)
    return events, path


def test_the_stance_path_is_every_stride_th_step_and_at_most_the_bound() -> None:
    """At dt = 0.1 ms a 10 s run has ~40,000 stance steps; with room for 1,000 points the
    recorder keeps every 64th (the stride doubles each time the buffer fills), exactly the
    points an unbounded recording has at those steps, and the same events."""
    events_all, every_step = _record(10**6)
    events, kept = _record(1_000)
    assert len(every_step) > 30_000
    stride = 1 << int(np.ceil(np.log2(len(every_step) / 1_000)))
    assert 500 <= len(kept) <= 1_000
    np.testing.assert_array_equal(kept, every_step[::stride][: len(kept)])
    np.testing.assert_array_equal(events, events_all)


def test_a_trace_reports_its_stride_and_keeps_its_path_bounded() -> None:
    scenario = sim.Scenario(t_max=10.0, dt=1e-4)
    tr = sim.trace(None, STABLE_START, "online", scenario=scenario, path_points=1_000)
    apexes = len(tr.apex_t)
    assert tr.success and apexes > 20
    assert tr.path_stride == 64
    # the path: every liftoff, apex and touchdown, ≤ 1,000 stance points and ≤ 1,000 flight ones
    assert len(tr.path_t) <= 3 * apexes + 2_000
    assert np.all(np.diff(tr.path_t) >= 0)  # one episode, in time order
    assert [e.kind for e in tr.events[:3]] == ["apex", "touchdown", "liftoff"]
