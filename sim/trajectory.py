"""Trajectories of single lanes, for plots: apex events, α and k over time, and the body path.

The same kernel as :func:`sim.evaluate` runs the lane (a batch of one) with a recorder attached;
nothing of the physics is repeated here. Flights in the path are the exact parabolas between the
recorded liftoff, apex and touchdown points.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from sim import genome as gn
from sim.evaluate import make_problem
from sim.kernel import run_lanes
from sim.params import Adapt, Body, Mode, Rules, Scenario


class Event(NamedTuple):
    """One event of a run: kind is apex, touchdown, liftoff, fall or survive."""

    kind: str
    t: float  # s
    x: float  # m
    y: float  # m (NaN for fall and survive)
    vx: float  # m/s (NaN where not recorded)
    alpha: float  # deg, in force after the event
    k: float  # N/m
    episode: int


@dataclass(frozen=True)
class Trajectory:
    """One lane's run(s). Offline runs hold every episode, numbered from 1 in ``episode``.

    Per apex (shape (n_apex,)): apex_t (s), apex_x (m), apex_y (m), apex_vx (m/s), alpha (deg)
    and k (N/m) in
    force after that apex's update, episode. Path (shape (n_path,)): path_t, path_x, path_y,
    path_episode. success, recovery, final alpha/k and distance are those of :func:`sim.evaluate`.
    """

    apex_t: np.ndarray
    apex_x: np.ndarray
    apex_y: np.ndarray
    apex_vx: np.ndarray
    alpha: np.ndarray
    k: np.ndarray
    episode: np.ndarray
    path_t: np.ndarray
    path_x: np.ndarray
    path_y: np.ndarray
    path_episode: np.ndarray
    events: tuple[Event, ...]
    success: bool
    recovery: float
    final_alpha: float
    final_k: float
    distance: float


class _Log:
    """A :class:`sim.kernel.Recorder` that keeps everything of a one-lane run in lists."""

    def __init__(self) -> None:
        self.events: list[Event] = []
        self.samples: list[tuple[int, float, float, float]] = []

    def event(
        self, kind: str, lane: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray,
        vx: np.ndarray, alpha: np.ndarray, k: np.ndarray, episode: np.ndarray,
    ) -> None:  # fmt: skip
        for i in range(lane.size):
            self.events.append(
                Event(kind, float(t[i]), float(x[i]), float(y[i]), float(vx[i]),
                      float(alpha[i]), float(k[i]), int(episode[i]))
            )  # fmt: skip

    def stance(
        self, lane: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray, episode: np.ndarray
    ) -> None:
        for i in range(lane.size):
            self.samples.append((int(episode[i]), float(t[i]), float(x[i]), float(y[i])))


def trace(
    genome: object | None,
    start: tuple[float, float],
    mode: Mode | str = Mode.ONLINE,
    *,
    scenario: Scenario | None = None,
    adapt: Adapt | str = Adapt.BOTH,
    body: Body | None = None,
    rules: Rules | None = None,
    flight_samples: int = 12,
) -> Trajectory:
    """Run one lane from start = (angle in deg, stiffness in N/m) and keep its trajectory.

    ``genome`` None is the non-adapting baseline. ``flight_samples`` points per flight half.
    The lane runs without the SPEC §6 shortcut (a skipped stride has no path to draw); its
    discrete results equal :func:`sim.evaluate`'s, the continuous ones agree to ~1e-8 relative
    when the shortcut skipped strides there (docs/MODEL.md).
    """
    if genome is None:
        genome, adapt = gn.BASELINE, Adapt.NONE
    genes = gn.validate(genome)[:1]
    scenario = replace(scenario or Scenario(), shortcut=False)
    problem = make_problem(mode, scenario=scenario, adapt=adapt, body=body, rules=rules)
    log = _Log()
    out = run_lanes(genes, np.array([start[0]], float), np.array([start[1]], float), problem, log)
    apexes = [e for e in log.events if e.kind == "apex"]
    path = _path(log, problem.body.gravity, flight_samples)
    return Trajectory(
        apex_t=np.array([e.t for e in apexes]),
        apex_x=np.array([e.x for e in apexes]),
        apex_y=np.array([e.y for e in apexes]),
        apex_vx=np.array([e.vx for e in apexes]),
        alpha=np.array([e.alpha for e in apexes]),
        k=np.array([e.k for e in apexes]),
        episode=np.array([e.episode for e in apexes], dtype=int),
        path_t=path[:, 0],
        path_x=path[:, 1],
        path_y=path[:, 2],
        path_episode=path[:, 3].astype(int),
        events=tuple(log.events),
        success=bool(out.success[0]),
        recovery=float(out.recovery[0]),
        final_alpha=float(out.alpha[0]),
        final_k=float(out.k[0]),
        distance=float(out.distance[0]),
    )


def _path(log: _Log, gravity: float, samples: int) -> np.ndarray:
    """Rows (t, x, y, episode), ordered by episode then time: stance samples, the liftoff, apex
    and touchdown points, and each flight sampled on its exact parabola."""
    points = [(e, t, x, y) for e, t, x, y in log.samples]
    apex: tuple[float, float, float] | None = None
    liftoff: tuple[float, float] | None = None
    for kind, t, x, y, _, _, _, episode in log.events:
        if kind in ("fall", "survive"):
            apex = liftoff = None
            continue
        points.append((episode, t, x, y))
        if kind == "apex":
            if liftoff is not None:
                points += _parabola(liftoff, (t, x), (t, x, y), gravity, samples, episode)
            apex, liftoff = (t, x, y), None
        elif kind == "touchdown" and apex is not None:
            points += _parabola((apex[0], apex[1]), (t, x), apex, gravity, samples, episode)
        elif kind == "liftoff":
            liftoff = (t, x)
    points.sort()
    return np.array([(t, x, y, e) for e, t, x, y in points], dtype=float).reshape(-1, 4)


def _parabola(
    a: tuple[float, float], b: tuple[float, float], apex: tuple[float, float, float],
    gravity: float, samples: int, episode: int,
) -> list[tuple[int, float, float, float]]:  # fmt: skip
    """Interior points (episode, t, x, y) of the ballistic arc from (t, x) = a to b."""
    t = np.linspace(a[0], b[0], samples + 1)[1:-1]
    speed = (b[1] - a[1]) / (b[0] - a[0]) if b[0] > a[0] else 0.0
    x = a[1] + speed * (t - a[0])
    y = apex[2] - 0.5 * gravity * (t - apex[0]) ** 2
    return [(episode, float(ti), float(xi), float(yi)) for ti, xi, yi in zip(t, x, y, strict=True)]
