"""Rule sets (SPEC §3): a genome is a plain float array of ten genes.

| index | gene (α / k) | name        | values                                               |
|-------|--------------|-------------|------------------------------------------------------|
| 0 / 5 | 1 / 6        | direction   | 1 = Increase (moves with the signal), 0 = Decrease   |
| 1 / 6 | 2 / 7        | rise mode   | 1 = Fixed, 0 = Unfixed: step size when r > 0         |
| 2 / 7 | 3 / 8        | fall mode   | the same when r <= 0                                 |
| 3 / 8 | 4 / 9        | rise amount | real in [0.01, 0.99]: fixed amount or learning rate  |
| 4 / 9 | 5 / 10       | fall amount | the same when r <= 0                                 |

A population is an array of shape (n, 10). The update of one parameter p for a relative change r
of the learning signal is Δp = s·m with s = +1 when (direction is Increase) == (r > 0), else −1,
and m = amount·F_p (Fixed) or amount·|r|·U_p (Unfixed). The kernel applies it, in one place:
:func:`sim.kernel.rule_table` (the coefficients per rule set) and :func:`sim.lane.rule_delta`;
:func:`sim.kernel.rule_updates` runs that code for given signals r.

Imports no kernel (no Numba): validating, parsing and rendering a rule set is light.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

if TYPE_CHECKING:
    import numpy as np

N_GENES = 10
BINARY_GENES = (0, 1, 2, 5, 6, 7)
REAL_GENES = (3, 4, 8, 9)
AMOUNT_MIN, AMOUNT_MAX = 0.01, 0.99
ANGLE, STIFFNESS = 0, 5  # offset of each parameter's five genes

#: The genes of the non-adapting model (SPEC §4): valid, but only ever used with adaptation
#: switched off (``adapt="none"``); the command line calls the model ``baseline``.
#: :data:`BASELINE` is them as an array, shape (10,).
BASELINE_GENES = (0.0, 0.0, 0.0, 0.01, 0.01, 0.0, 0.0, 0.0, 0.01, 0.01)
#: How the non-adapting model is written where a rule set's rendering would be.
NON_ADAPTING = "non-adapting (fixed angle and stiffness)"


class GenomeError(ValueError):
    """A genome that is not a valid rule set; the message says which gene and why."""


def validate(genomes: object) -> np.ndarray:
    """Return ``genomes`` as a float array of shape (n, 10), or raise GenomeError.

    Accepts one genome (shape (10,)) or many (shape (n, 10)); the result is always 2-D.
    """
    import numpy as np

    try:
        arr = np.array(genomes, dtype=float)
    except (TypeError, ValueError):
        raise GenomeError("a genome must be ten numbers") from None
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2:
        raise GenomeError(f"genomes must be lists of {N_GENES} numbers, got shape {arr.shape}")
    if arr.shape[1] != N_GENES:
        raise GenomeError(f"a genome must have {N_GENES} genes, got {arr.shape[1]}")
    finite = np.isfinite(arr)
    if not finite.all():
        row, col = np.argwhere(~finite)[0]
        raise GenomeError(f"gene {col + 1} must be a finite number, got {arr[row, col]}")
    binary = arr[:, BINARY_GENES]
    bad = ~np.isin(binary, (0.0, 1.0))
    if bad.any():
        row, col = np.argwhere(bad)[0]
        gene = BINARY_GENES[col] + 1
        raise GenomeError(f"gene {gene} must be 0 or 1, got {binary[row, col]:g}")
    real = arr[:, REAL_GENES]
    bad = (real < AMOUNT_MIN) | (real > AMOUNT_MAX)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        gene = REAL_GENES[col] + 1
        raise GenomeError(
            f"gene {gene} must be in [{AMOUNT_MIN}, {AMOUNT_MAX}], got {real[row, col]:g}"
        )
    return arr


def parse(text: str) -> np.ndarray:
    """Parse ten comma-separated numbers into a validated genome of shape (10,)."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise GenomeError(f"a genome is ten comma-separated numbers, got {text!r}") from None
    genome: np.ndarray = validate(values)[0]
    return genome


class ParameterRule(NamedTuple):
    """The five genes that adapt one parameter, by name."""

    increase: bool
    rise_fixed: bool
    fall_fixed: bool
    rise_amount: float
    fall_amount: float


def angle_rule(genome: np.ndarray | Sequence[float]) -> ParameterRule:
    """Genes 1–5 of one genome, shape (10,)."""
    return _rule(genome, ANGLE)


def stiffness_rule(genome: np.ndarray | Sequence[float]) -> ParameterRule:
    """Genes 6–10 of one genome, shape (10,)."""
    return _rule(genome, STIFFNESS)


def _rule(genome: np.ndarray | Sequence[float], offset: int) -> ParameterRule:
    g = validate(genome)[0, offset : offset + 5]
    return ParameterRule(bool(g[0]), bool(g[1]), bool(g[2]), float(g[3]), float(g[4]))


def render(genome: np.ndarray | Sequence[float]) -> str:
    """Readable form, e.g. 'angle: Decrease, rise Unfixed 0.10, fall Unfixed 0.42; stiffness: …'."""

    def part(name: str, rule: ParameterRule) -> str:
        direction = "Increase" if rule.increase else "Decrease"
        rise = "Fixed" if rule.rise_fixed else "Unfixed"
        fall = "Fixed" if rule.fall_fixed else "Unfixed"
        return (
            f"{name}: {direction}, rise {rise} {rule.rise_amount:.2f}, "
            f"fall {fall} {rule.fall_amount:.2f}"
        )

    return f"{part('angle', angle_rule(genome))}; {part('stiffness', stiffness_rule(genome))}"


if TYPE_CHECKING:
    BASELINE: np.ndarray
else:

    def __getattr__(name: str) -> Any:
        """``BASELINE``, the array of :data:`BASELINE_GENES`, made on first use (so that
        importing this module loads no NumPy) and kept."""
        if name != "BASELINE":
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        import numpy as np

        globals()["BASELINE"] = baseline = np.array(BASELINE_GENES, dtype=float)
        return baseline
