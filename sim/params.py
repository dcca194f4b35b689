"""Settings of the SLIP model, the start grid and a scenario (SPEC §1, §2, §4).

Every constant is SPEC.md's default; every one may be overridden. All are frozen dataclasses so
that they can be hashed, compared and shipped to Ray workers as they are.

Units: metres, seconds, kilograms, newtons per metre, degrees for angles.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np


class Mode(StrEnum):
    """When the rule set learns (SPEC §4)."""

    OFFLINE = "offline"  # between episodes, from the distance travelled
    ONLINE = "online"  # at every flight apex, from the change in kinetic energy


class Adapt(StrEnum):
    """Which parameters a rule set is allowed to change (the baseline changes none)."""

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

    mass: float = 80.0  # kg
    leg_length: float = 1.0  # m, rest length l0
    gravity: float = 9.81  # m/s²
    start_height: float = 1.0  # m above the ground
    start_speed: float = 5.0  # m/s, horizontal; vertical speed is 0 at the apex

    def __post_init__(self) -> None:
        for name in ("mass", "leg_length", "gravity", "start_height", "start_speed"):
            if not getattr(self, name) > 0:
                raise ValueError(f"Body.{name} must be > 0, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class Rules:
    """Scales of the rule update Δp = s·m (SPEC §3) and the online threshold (SPEC §4)."""

    fixed_step_angle: float = 5.0  # degrees, F_α
    fixed_step_stiffness: float = 5_000.0  # N/m, F_k
    gain_angle: float = 100.0  # degrees, U_α
    gain_stiffness: float = 100_000.0  # N/m, U_k
    threshold: float = 0.01  # online: parameters change only when |r| > threshold
    max_episodes: int = 100  # offline: episodes per start

    def __post_init__(self) -> None:
        if self.max_episodes < 1:
            raise ValueError(f"Rules.max_episodes must be >= 1, got {self.max_episodes}")
        if self.threshold < 0:
            raise ValueError(f"Rules.threshold must be >= 0, got {self.threshold}")


@dataclass(frozen=True)
class Scenario:
    """One experiment's time limits, integrator step and terrain (SPEC §1).

    The ground is at 0 until ``step_time``; every flight whose apex is at t >= ``step_time`` sees
    the ground at ``step_height`` (negative is a step down).
    """

    t_max: float = 100.0  # s, a run that has not fallen by then survives
    dt: float = 1e-3  # s, RK4 step of the stance phase
    step_height: float = 0.0  # m
    step_time: float = 50.0  # s
    shortcut: bool = True  # SPEC §6: skip ahead on periodic gaits (exact)

    def __post_init__(self) -> None:
        if not self.t_max > 0:
            raise ValueError(f"Scenario.t_max must be > 0, got {self.t_max!r}")
        if not 0 < self.dt <= 0.01:
            raise ValueError(f"Scenario.dt must be in (0, 0.01] s, got {self.dt!r}")
        if not np.isfinite(self.step_height):
            raise ValueError("Scenario.step_height must be finite")
        if self.step_time < 0:
            raise ValueError(f"Scenario.step_time must be >= 0, got {self.step_time!r}")

    def ground_at(self, t_apex: np.ndarray) -> np.ndarray:
        """Ground level (m) seen by flights whose apex is at ``t_apex`` (s); same shape."""
        return np.where(t_apex >= self.step_time, self.step_height, 0.0)


@dataclass(frozen=True)
class Axis:
    """``count`` values equally spaced from ``min`` to ``max`` inclusive."""

    min: float
    max: float
    count: int

    def __post_init__(self) -> None:
        if self.count < 1:
            raise ValueError(f"Axis.count must be >= 1, got {self.count}")
        if self.count > 1 and not self.max > self.min:
            raise ValueError(f"Axis.max ({self.max}) must exceed Axis.min ({self.min})")

    def values(self) -> np.ndarray:
        """The axis values, shape (count,)."""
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

    angles: Axis = field(default_factory=lambda: Axis(20.0, 90.0, 40))
    stiffness: Axis = field(default_factory=lambda: Axis(2_000.0, 80_000.0, 40))

    @property
    def shape(self) -> tuple[int, int]:
        return (self.angles.count, self.stiffness.count)

    @property
    def size(self) -> int:
        return self.angles.count * self.stiffness.count

    def starts(self) -> tuple[np.ndarray, np.ndarray]:
        """Start angle (deg) and stiffness (N/m) of every cell, each shape (size,), angle-major."""
        alpha, k = np.meshgrid(self.angles.values(), self.stiffness.values(), indexing="ij")
        return alpha.ravel(), k.ravel()
