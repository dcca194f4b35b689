"""Trajectories of single lanes, for plots: apex events, α and k over time, and the body path.

The same kernel as :func:`sim.evaluate` runs the lane, in its recording mode
(:func:`sim.kernel.record_lane`): every event is kept, and the stance path — one point per RK4
step, so a 100 s run at dt = 0.1 ms would have a million — is kept as at most ``path_points``
evenly spaced points. Flights in the path are the exact parabolas between the recorded liftoff,
apex and touchdown points, sampled with at most ``path_points`` points in all (fewer per flight
when a run has many). Nothing of the physics is repeated here.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from typing import NamedTuple

import numpy as np

from sim import genome as gn
from sim import lane as ln
from sim.kernel import record_lane
from sim.params import Adapt, Body, Mode, Rules, Scenario
from sim.problem import make_problem

#: The most stance points a trajectory keeps (evenly spaced over the run; events come on top).
PATH_POINTS = 4_096
_EVENTS_GUESS = 4_096  # room for events of a first run; a longer run is run again with room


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
    and k (N/m) in force after that apex's update, episode. ``events``: every event (also as
    the array ``event_table``). Path (shape (n_path,)): path_t,
    path_x, path_y, path_episode, ordered by episode then time; ``path_stride``: every how many
    RK4 steps a stance point was kept (1: all). success, recovery, final alpha/k and distance
    are those of :func:`sim.evaluate`.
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
    path_stride: int
    event_table: np.ndarray  # (n_events, 8): kind code (sim.lane), t, x, y, vx, α, k, episode
    success: bool
    recovery: float
    final_alpha: float
    final_k: float
    distance: float

    @cached_property
    def events(self) -> tuple[Event, ...]:
        """Every event of the run, in order (built from ``event_table`` when first asked)."""
        return tuple(_event(row) for row in self.event_table.tolist())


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
    path_points: int = PATH_POINTS,
) -> Trajectory:
    """Run one lane from start = (angle in deg, stiffness in N/m) and keep its trajectory.

    ``genome`` None is the non-adapting model. ``flight_samples`` points per flight half,
    fewer when the flights would have more than ``path_points`` in all; at most
    ``path_points`` stance points. The lane runs without the SPEC §6 shortcut (a
    skipped stride has no path to draw); its discrete results equal :func:`sim.evaluate`'s, the
    continuous ones agree to ~1e-8 relative when the shortcut skipped strides there
    (docs/MODEL.md).
    """
    if genome is None:
        genome, adapt = gn.BASELINE, Adapt.NONE
    genes = gn.validate(genome)[:1]
    scenario = replace(scenario or Scenario(), shortcut=False)
    problem = make_problem(mode, scenario=scenario, adapt=adapt, body=body, rules=rules)
    room = _EVENTS_GUESS
    while True:
        out, events, path, happened = record_lane(
            genes, start[0], start[1], problem, room, path_points
        )
        if happened <= room:
            break
        room = happened
    apex = events[events[:, 0] == ln.APEX]
    points = _path(events, path, problem.body.gravity, flight_samples, path_points)
    return Trajectory(
        apex_t=apex[:, 1],
        apex_x=apex[:, 2],
        apex_y=apex[:, 3],
        apex_vx=apex[:, 4],
        alpha=apex[:, 5],
        k=apex[:, 6],
        episode=apex[:, 7].astype(int),
        path_t=points[:, 0],
        path_x=points[:, 1],
        path_y=points[:, 2],
        path_episode=points[:, 3].astype(int),
        path_stride=_stride(path, problem.scenario.dt),
        event_table=events,
        success=bool(out.success[0]),
        recovery=float(out.recovery[0]),
        final_alpha=float(out.alpha[0]),
        final_k=float(out.k[0]),
        distance=float(out.distance[0]),
    )


def _event(row: list[float]) -> Event:
    """An :class:`Event` from a recorded row (kind code, t, x, y, vx, α, k, episode)."""
    kind, t, x, y, vx, alpha, k, episode = row
    return Event(ln.EVENT_NAMES[int(kind)], t, x, y, vx, alpha, k, int(episode))


def _stride(path: np.ndarray, dt: float) -> int:
    """Every how many RK4 steps the recorder kept a stance point (from the first two)."""
    if len(path) < 2 or path[1, 3] != path[0, 3]:
        return 1
    stride: int = round((path[1, 0] - path[0, 0]) / dt)
    return max(1, stride)


def _path(
    events: np.ndarray, stance: np.ndarray, gravity: float, samples: int, most: int
) -> np.ndarray:
    """Rows (t, x, y, episode), ordered by episode then time: the stance points, the liftoff,
    apex and touchdown points, and each flight half sampled on its exact parabola (at most
    ``samples`` − 1 interior points each, at most ``most`` in all)."""
    kind = events[:, 0]
    points = [stance, events[(kind != ln.FALL) & (kind != ln.SURVIVE)][:, [1, 2, 3, 7]]]
    a, b = events[:-1], events[1:]
    rising = (a[:, 0] == ln.LIFTOFF) & (b[:, 0] == ln.APEX)  # liftoff → apex
    falling = (a[:, 0] == ln.APEX) & (b[:, 0] == ln.TOUCHDOWN)  # apex → touchdown
    halves = int(rising.sum() + falling.sum())
    samples = min(samples, most // max(1, halves) + 1)
    frac = np.arange(1, samples) / samples
    for pairs, top in ((rising, b), (falling, a)):
        lo, hi, apex = a[pairs], b[pairs], top[pairs]
        t = lo[:, 1:2] + (hi[:, 1:2] - lo[:, 1:2]) * frac  # (flights, samples − 1)
        span = hi[:, 1:2] - lo[:, 1:2]
        speed = np.divide(hi[:, 2:3] - lo[:, 2:3], span, out=np.zeros_like(span), where=span > 0)
        x = lo[:, 2:3] + speed * (t - lo[:, 1:2])
        y = apex[:, 3:4] - 0.5 * gravity * (t - apex[:, 1:2]) ** 2
        episode = np.broadcast_to(lo[:, 7:8], t.shape)
        points.append(np.stack([t, x, y, episode], axis=-1).reshape(-1, 4))
    path = np.concatenate(points)
    return path[np.lexsort((path[:, 2], path[:, 1], path[:, 0], path[:, 3]))]
