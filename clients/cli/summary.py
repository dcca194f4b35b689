"""Per-genome figures of an :class:`sim.Evaluation`, as JSON-ready dicts.

One record per genome: the genome (``None`` for the baseline), its rendering, the mode, the
fitness figures of SPEC §4 and every grid and scenario setting, so that a record alone says how
to reproduce it.
"""

from dataclasses import asdict
from typing import Any

import numpy as np

import sim

BASELINE_RENDERING = "baseline"


def is_baseline(evaluation: sim.Evaluation) -> bool:
    """Whether the evaluation is of the non-adapting model (adaptation switched off)."""
    return evaluation.problem.adapt is sim.Adapt.NONE


def recovery_unit(mode: sim.Mode | str) -> str:
    """The unit of recovery: failed episodes offline, seconds online (SPEC §4)."""
    return "episodes" if sim.Mode(mode) is sim.Mode.OFFLINE else "s"


def rendering(evaluation: sim.Evaluation, index: int) -> str:
    """Readable form of genome ``index`` (``baseline`` for the non-adapting model)."""
    if is_baseline(evaluation):
        return BASELINE_RENDERING
    return sim.genome.render(evaluation.genomes[index])


def records(evaluation: sim.Evaluation) -> list[dict[str, Any]]:
    """One JSON-ready record per genome of ``evaluation``, in order."""
    baseline = is_baseline(evaluation)
    problem = evaluation.problem
    starts = evaluation.grid.size
    successes = evaluation.success.reshape(len(evaluation.genomes), -1).sum(axis=1)
    result = []
    for i, genes in enumerate(evaluation.genomes):
        result.append(
            {
                "genome": None if baseline else [float(g) for g in genes],
                "rendering": rendering(evaluation, i),
                "mode": str(problem.mode),
                "adapt": str(problem.adapt),
                "success_rate": float(evaluation.success_rate[i]),
                "mean_recovery": float(evaluation.mean_recovery[i]),
                "recovery_unit": recovery_unit(problem.mode),
                "successes": int(successes[i]),
                "starts": int(starts),
                "grid": _plain(asdict(evaluation.grid)),
                "scenario": _plain(asdict(problem.scenario)),
            }
        )
    return result


def _plain(value: Any) -> Any:
    """``value`` with numpy scalars turned into Python numbers (for ``json.dumps``)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    return value
