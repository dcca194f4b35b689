"""Settings of the SLIP model, the start grid and a scenario (SPEC §1, §2, §4).

Every constant is SPEC's default (docs/MODEL.md); every one may be overridden. All are frozen
dataclasses so that they can be hashed, compared and shipped to Ray workers as they are.

Each field is the one declaration of its setting: type, default and, in a
:class:`sim.settings.Setting`, unit, meaning, the model's bounds (checked here) and a request's
limits (the service's API and ``slipevo analyze``; see :mod:`sim.settings`). Units: metres,
seconds, kilograms, newtons per metre, degrees for angles.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING, Annotated, Literal

from sim.settings import CONFIG, Interval, Setting, check

if TYPE_CHECKING:
    import numpy as np

#: The longest time a request may simulate, s (10 × SPEC's 100 s).
MAX_TIME = 1000.0
#: The largest leg stiffness a request may start from (and a fixed stiffness step), N/m.
MAX_STIFFNESS = 1e7
#: A request's body mass, kg, and leg length, m: from a toy's to far beyond any hopper's. A
#: lighter body makes k/m too large for the RK4 step (non-finite states), a shorter leg likewise.
MIN_MASS, MAX_MASS = 0.1, 1e4
MIN_LEG, MAX_LENGTH = 0.01, 100.0
#: A request's largest gravity, m/s²; start height, m; start speed, m/s.
MAX_GRAVITY = 100.0
MAX_SPEED = 100.0
#: A request's largest fixed angle step, deg: α lives in (0°, 90°), a larger step always falls.
MAX_ANGLE_STEP = 90.0
#: A request's largest gains (10 × SPEC's U_α = 100°, U_k = 100,000 N/m).
MAX_GAIN_ANGLE = 1_000.0
MAX_GAIN_STIFFNESS = 1e6
#: A request's most offline episodes per start (10 × SPEC's 100).
MAX_EPISODES = 1000


#: A request's bounds on a step height, m (one definition for ``step_height`` and every value of
#: ``step_heights``).
STEP_LIMITS = Interval(ge=-100, le=100)
#: How many terrains a terrain set may hold (``Scenario.step_heights``).
MAX_TERRAINS = 16


#: The unit of a recovery: SPEC §4's recovery time online, failed episodes offline.
RecoveryUnit = Literal["seconds", "episodes"]


class Mode(StrEnum):
    """When the rule set learns (SPEC §4)."""

    OFFLINE = "offline"  # between episodes, from the distance travelled
    ONLINE = "online"  # at every flight apex, from the change in kinetic energy

    @property
    def recovery_unit(self) -> RecoveryUnit:
        """The unit of a recovery in this mode: ``episodes`` offline, ``seconds`` online."""
        return "episodes" if self is Mode.OFFLINE else "seconds"


class Adapt(StrEnum):
    """Which parameters a rule set is allowed to change (the non-adapting model changes none)."""

    BOTH = "both"
    ANGLE = "angle"
    STIFFNESS = "stiffness"
    NONE = "none"

    @property
    def angle(self) -> bool:
        return self in (Adapt.BOTH, Adapt.ANGLE)

    @property
    def stiffness(self) -> bool:
        return self in (Adapt.BOTH, Adapt.STIFFNESS)


@dataclass(frozen=True)
class Body:
    """The hopper and its start state (SPEC §1). The start is an apex at x = 0, t = 0."""

    __pydantic_config__ = CONFIG

    mass: Annotated[
        float, Setting("kg", "body mass", gt=0, limits=Interval(ge=MIN_MASS, le=MAX_MASS))
    ] = 80.0
    leg_length: Annotated[
        float,
        Setting("m", "rest length l0 of the leg", gt=0,
                limits=Interval(ge=MIN_LEG, le=MAX_LENGTH)),
    ] = 1.0  # fmt: skip
    gravity: Annotated[
        float, Setting("m/s²", "gravitational acceleration", gt=0, limits=Interval(le=MAX_GRAVITY))
    ] = 9.81
    start_height: Annotated[
        float, Setting("m", "start apex above the ground", gt=0, limits=Interval(le=MAX_LENGTH))
    ] = 1.0
    start_speed: Annotated[
        float,
        Setting("m/s", "horizontal start speed (vertical: 0 at the apex)", gt=0,
                limits=Interval(le=MAX_SPEED)),
    ] = 5.0  # fmt: skip

    def __post_init__(self) -> None:
        check(self)


@dataclass(frozen=True)
class Rules:
    """Scales of the rule update Δp = s·m (SPEC §3) and the online threshold (SPEC §4)."""

    __pydantic_config__ = CONFIG

    # a step or gain of 0 would switch a rule off (adapt does that), a negative one turn it round
    fixed_step_angle: Annotated[
        float, Setting("deg", "fixed step F_α", gt=0, limits=Interval(le=MAX_ANGLE_STEP))
    ] = 5.0
    fixed_step_stiffness: Annotated[
        float, Setting("N/m", "fixed step F_k", gt=0, limits=Interval(le=MAX_STIFFNESS))
    ] = 5_000.0
    gain_angle: Annotated[
        float, Setting("deg", "gain U_α", gt=0, limits=Interval(le=MAX_GAIN_ANGLE))
    ] = 100.0
    gain_stiffness: Annotated[
        float, Setting("N/m", "gain U_k", gt=0, limits=Interval(le=MAX_GAIN_STIFFNESS))
    ] = 100_000.0
    # a fall in kinetic energy has |r| <= 1: a threshold of 1 or more would ignore every fall
    threshold: Annotated[
        float,
        Setting("", "online: parameters change only when |r| exceeds it", ge=0,
                limits=Interval(lt=1)),
    ] = 0.01  # fmt: skip
    max_episodes: Annotated[
        int,
        Setting("", "offline: episodes per start", ge=1, limits=Interval(le=MAX_EPISODES)),
    ] = 100

    def __post_init__(self) -> None:
        check(self)


@dataclass(frozen=True)
class Scenario:
    """One experiment's time limits, integrator step and terrain (SPEC §1).

    The ground is at 0 until ``step_time``; every flight whose apex is at t >= ``step_time`` sees
    the ground at ``step_height`` (negative is a step down).

    A terrain set: ``step_heights`` (1–16 heights, m, each within a request's bounds on
    ``step_height``) evaluates every rule set on each of these terrains, all stepping at
    ``step_time``, instead of the one of ``step_height`` (which must then be left at 0: the two
    are exclusive). :attr:`terrains` is the tuple of heights the scenario evaluates either way.
    """

    __pydantic_config__ = CONFIG

    t_max: Annotated[
        float,
        Setting("s", "a run that has not fallen by then survives", gt=0,
                limits=Interval(le=MAX_TIME)),
    ] = 100.0  # fmt: skip
    # SPEC's 1 ms agrees with 0.1 ms; a request's steps below 1e-5 s only add rounding and cost
    dt: Annotated[
        float,
        Setting("s", "RK4 step of the stance phase", gt=0, le=0.01, limits=Interval(ge=1e-5)),
    ] = 1e-3
    step_height: Annotated[
        float,
        Setting("m", "ground level from step_time on (negative: a step down)",
                limits=STEP_LIMITS),
    ] = 0.0  # fmt: skip
    step_time: Annotated[
        float,
        Setting("s", "flights with an apex at or after it see step_height", ge=0,
                limits=Interval(le=MAX_TIME)),
    ] = 50.0  # fmt: skip
    shortcut: Annotated[bool, Setting("", "skip ahead on periodic gaits (SPEC §6, exact)")] = True
    step_heights: Annotated[
        tuple[float, ...] | None,
        Setting("m", "a terrain set: evaluate on each of these step heights at step_time "
                "(exclusive with step_height)", limits=STEP_LIMITS,
                count=Interval(ge=1, le=MAX_TERRAINS), omit_default=True),
    ] = None  # fmt: skip

    def __post_init__(self) -> None:
        if self.step_heights is not None:
            object.__setattr__(self, "step_heights", tuple(float(h) for h in self.step_heights))
        check(self)
        if self.step_heights is not None and self.step_height != 0.0:
            raise ValueError(
                "Scenario.step_height and Scenario.step_heights are exclusive: give a terrain "
                f"set or one step height, got step_height {self.step_height!r} and "
                f"step_heights {list(self.step_heights)!r}"
            )

    @property
    def terrains(self) -> tuple[float, ...]:
        """The step heights (m) this scenario evaluates: ``step_heights``, or ``(step_height,)``."""
        return self.step_heights if self.step_heights is not None else (self.step_height,)

    @property
    def is_terrain_set(self) -> bool:
        """Whether the scenario is a terrain set (``step_heights`` given)."""
        return self.step_heights is not None

    def on_terrain(self, step_height: float) -> Scenario:
        """This scenario on the single terrain ``step_height`` (m), without a terrain set."""
        return dataclasses.replace(self, step_height=step_height, step_heights=None)


@dataclass(frozen=True)
class Axis:
    """``count`` values equally spaced from ``min`` to ``max`` inclusive (the unit and limits of
    ``min`` and ``max`` are those of the grid axis)."""

    __pydantic_config__ = CONFIG

    min: Annotated[float, Setting("", "the first value", inherit=True)]
    max: Annotated[float, Setting("", "the last value", inherit=True)]
    count: Annotated[int, Setting("", "number of values", ge=1, limits=Interval(le=200))]

    def __post_init__(self) -> None:
        check(self)
        if self.count > 1 and not self.max > self.min:
            raise ValueError(
                f"max must exceed min when count > 1 (Axis.min {self.min}, Axis.max {self.max})"
            )

    def values(self) -> np.ndarray:
        """The axis values, shape (count,)."""
        import numpy as np

        if self.count == 1:
            return np.array([float(self.min)])
        return np.linspace(self.min, self.max, self.count)

    @classmethod
    def parse(cls, text: str) -> Axis:
        """Parse ``"min:max:count"`` as used on the command line."""
        parts = text.split(":")
        if len(parts) != 3:
            raise ValueError(f"expected MIN:MAX:COUNT, got {text!r}")
        try:
            return cls(float(parts[0]), float(parts[1]), int(parts[2]))
        except ValueError as exc:
            raise ValueError(f"bad axis {text!r}: {exc}") from None


@dataclass(frozen=True)
class Grid:
    """The start grid of SPEC §2: angles (degrees) × stiffnesses (N/m), angle-major order."""

    __pydantic_config__ = CONFIG

    angles: Annotated[
        Axis,
        Setting("deg", "start angles of attack, from the horizontal", limits=Interval(gt=0, le=90)),
    ] = field(default_factory=lambda: Axis(20.0, 90.0, 40))
    stiffness: Annotated[
        Axis,
        Setting("N/m", "start leg stiffnesses", limits=Interval(gt=0, le=MAX_STIFFNESS)),
    ] = field(default_factory=lambda: Axis(2_000.0, 80_000.0, 40))

    @property
    def shape(self) -> tuple[int, int]:
        return (self.angles.count, self.stiffness.count)

    @property
    def size(self) -> int:
        return self.angles.count * self.stiffness.count

    def starts(self) -> tuple[np.ndarray, np.ndarray]:
        """Start angle (deg) and stiffness (N/m) of every cell, each shape (size,), angle-major."""
        import numpy as np

        alpha, k = np.meshgrid(self.angles.values(), self.stiffness.values(), indexing="ij")
        return alpha.ravel(), k.ravel()
