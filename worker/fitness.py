"""A rule set's fitness over the start grid (SPEC §4), the two selection criteria (SPEC §5) and
how a terrain set's per-terrain figures fold into them."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np


class Criterion(StrEnum):
    """What the genetic algorithm optimises (SPEC §5)."""

    SUCCESS_RATE = "success_rate"  # maximise success rate; ties: lower mean recovery
    RECOVERY_TIME = "recovery_time"  # minimise mean recovery; ties: higher success rate


class Aggregate(StrEnum):
    """How the figures of a terrain set's terrains become a genome's two figures."""

    MEAN = "mean"  # success rate and mean recovery over all terrain × start lanes
    MIN = "min"  # the worst terrain's figures, under the criterion's ordering and tie-breaks


@dataclass(frozen=True, eq=False)
class Fitness:
    """Fitness of n genomes, one entry per genome, and its figures per terrain.

    success_rate: percentage of the starts that succeed, shape (n,), in [0, 100].
    mean_recovery: recovery averaged over the starts, failures counted at the cap, shape (n,);
    episodes in offline mode, seconds in online mode.
    terrain_success_rate, terrain_mean_recovery: the same per terrain of the scenario's
    ``terrains``, shape (n, T); None (the default) is one terrain, whose figures are the two
    above. Over a terrain set the two aggregates are those of the lane mean (the evaluators'
    figures) or of :meth:`aggregated`.

    The arrays are float64 copies and read-only.
    """

    success_rate: np.ndarray
    mean_recovery: np.ndarray
    terrain_success_rate: np.ndarray | None = None
    terrain_mean_recovery: np.ndarray | None = None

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
        given = (self.terrain_success_rate is None, self.terrain_mean_recovery is None)
        if given[0] != given[1]:
            raise ValueError("terrain_success_rate and terrain_mean_recovery go together")
        per_success = success[:, None] if given[0] else _frozen(self.terrain_success_rate)
        per_recovery = recovery[:, None] if given[1] else _frozen(self.terrain_mean_recovery)
        if per_success.ndim != 2 or per_success.shape[0] != len(success):
            raise ValueError(f"per-terrain figures must have shape (n, T), got {per_success.shape}")
        if per_success.shape != per_recovery.shape or per_success.shape[1] < 1:
            raise ValueError("per-terrain figures must have the same shape (n, T), T >= 1")
        object.__setattr__(self, "terrain_success_rate", _frozen(per_success))
        object.__setattr__(self, "terrain_mean_recovery", _frozen(per_recovery))

    def __len__(self) -> int:
        return len(self.success_rate)

    @property
    def terrain_count(self) -> int:
        """T, the number of terrains."""
        return int(self.per_terrain()[0].shape[1])

    def per_terrain(self) -> tuple[np.ndarray, np.ndarray]:
        """(success rate, mean recovery) per genome and terrain, each shape (n, T)."""
        assert self.terrain_success_rate is not None and self.terrain_mean_recovery is not None
        return self.terrain_success_rate, self.terrain_mean_recovery

    def equals(self, other: Fitness) -> bool:
        """Bit-for-bit equality of every array (NaN never occurs in a fitness)."""
        import numpy as np

        mine, theirs = self.per_terrain(), other.per_terrain()
        return (
            np.array_equal(self.success_rate, other.success_rate)
            and np.array_equal(self.mean_recovery, other.mean_recovery)
            and all(np.array_equal(a, b) for a, b in zip(mine, theirs, strict=True))
        )

    def aggregated(self, aggregate: Aggregate | str, criterion: Criterion | str) -> Fitness:
        """This fitness with its two figures folded per ``aggregate``: ``mean`` keeps them (the
        mean over all terrain × start lanes); ``min`` takes, per genome, the figures of its
        worst terrain under ``criterion`` (success_rate: the lowest success rate, ties: the
        higher mean recovery; recovery_time: the highest mean recovery, ties: the lower success
        rate). One terrain: unchanged either way."""
        if Aggregate(aggregate) is Aggregate.MEAN or self.terrain_count == 1:
            return self
        import numpy as np

        success, recovery = self.per_terrain()
        worst = worst_terrain(success, recovery, criterion=criterion)
        rows = np.arange(len(self))
        return Fitness(success[rows, worst], recovery[rows, worst], success, recovery)


def worst_terrain(
    success_rate: np.ndarray, mean_recovery: np.ndarray, *, criterion: Criterion | str
) -> np.ndarray:
    """Per genome, the index of its worst terrain, shape (n,), from figures of shape (n, T):
    the last under the criterion's ordering (:func:`worker.operators.rank`); of equal terrains
    the first."""
    import numpy as np

    if Criterion(criterion) is Criterion.SUCCESS_RATE:
        order = np.lexsort((-mean_recovery, success_rate), axis=-1)
    else:
        order = np.lexsort((success_rate, -mean_recovery), axis=-1)
    worst: np.ndarray = order[:, 0]
    return worst


def _frozen(values: np.ndarray | None) -> np.ndarray:
    import numpy as np

    arr = np.array(values, dtype=np.float64, copy=True)
    arr.flags.writeable = False
    return arr
