"""A rule set's fitness over the start grid (SPEC §4) and the two selection criteria (SPEC §5)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np


class Criterion(StrEnum):
    """What the genetic algorithm optimises (SPEC §5)."""

    SUCCESS_RATE = "success_rate"  # maximise success rate; ties: lower mean recovery
    RECOVERY_TIME = "recovery_time"  # minimise mean recovery; ties: higher success rate


@dataclass(frozen=True, eq=False)
class Fitness:
    """Fitness of n genomes, one entry per genome.

    success_rate: percentage of the grid's starts that succeed, shape (n,), in [0, 100].
    mean_recovery: recovery averaged over all starts, failures counted at the cap, shape (n,);
    episodes in offline mode, seconds in online mode.

    The arrays are float64 copies and read-only.
    """

    success_rate: np.ndarray
    mean_recovery: np.ndarray

    def __post_init__(self) -> None:
        success = _frozen(self.success_rate)
        recovery = _frozen(self.mean_recovery)
        if success.ndim != 1 or success.shape != recovery.shape:
            raise ValueError(
                f"success_rate and mean_recovery must be 1-D of the same length, "
                f"got {success.shape} and {recovery.shape}"
            )
        object.__setattr__(self, "success_rate", success)
        object.__setattr__(self, "mean_recovery", recovery)

    def __len__(self) -> int:
        return len(self.success_rate)

    def equals(self, other: Fitness) -> bool:
        """Bit-for-bit equality of both arrays (NaN never occurs in a fitness)."""
        return np.array_equal(self.success_rate, other.success_rate) and np.array_equal(
            self.mean_recovery, other.mean_recovery
        )


def _frozen(values: np.ndarray) -> np.ndarray:
    arr = np.array(values, dtype=np.float64, copy=True)
    arr.flags.writeable = False
    return arr
