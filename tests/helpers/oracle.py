"""Expectations that do not come from the kernel: the plain-Python reference of tests/sim
(``reference.py``, written from docs/MODEL.md alone) run lane by lane over a grid.

Tests of the CLI and the analyses compare their figures with these, so a wrong kernel, a wrong
setting passed on, or a figure taken from the wrong lanes fails them (the kernel's own lanes
agree with the reference to the tolerances of tests/sim/test_reference_agreement.py: success
exact, recovery to 1e-6).
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

import sim

_REFERENCE = Path(__file__).resolve().parents[1] / "sim" / "reference.py"


def reference() -> ModuleType:
    """tests/sim/reference.py as the module ``reference`` (the one tests/sim imports, if loaded)."""
    if "reference" not in sys.modules:
        spec = importlib.util.spec_from_file_location("reference", _REFERENCE)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules["reference"] = module
        spec.loader.exec_module(module)
    return sys.modules["reference"]


@dataclass(frozen=True)
class Expected:
    """The reference's figures of one rule set on a grid; arrays are (n_angles, n_stiffness)."""

    success: np.ndarray
    recovery: np.ndarray
    alpha: np.ndarray
    k: np.ndarray

    @property
    def success_rate(self) -> float:
        """Percentage of the starts that succeed."""
        return 100.0 * float(self.success.mean())

    @property
    def mean_recovery(self) -> float:
        """Recovery averaged over the starts, failures at the cap."""
        return float(self.recovery.mean())


def expected(
    genome: Sequence[float] | None,
    mode: str,
    grid: sim.Grid,
    scenario: sim.Scenario,
    *,
    rules: sim.Rules | None = None,
    adapt: str = "both",
) -> Expected:
    """The reference's lanes for every start of ``grid`` (``genome`` None: non-adapting)."""
    ref = reference()
    genes = [0.0] * 10 if genome is None else [float(gene) for gene in genome]
    adapt = "none" if genome is None else adapt
    lanes = [
        ref.lane(genes, a, k, mode, adapt=adapt, rules=rules, scenario=scenario)
        for a, k in zip(*grid.starts(), strict=True)
    ]
    shape = (grid.angles.count, grid.stiffness.count)

    def field(name: str, dtype: type) -> np.ndarray:
        return np.array([getattr(lane, name) for lane in lanes], dtype).reshape(shape)

    return Expected(field("success", bool), field("recovery", float), field("alpha", float),
                    field("k", float))  # fmt: skip
