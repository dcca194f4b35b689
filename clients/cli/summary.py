"""Per-genome figures of an :class:`sim.Evaluation`, as JSON-ready dicts.

One record per genome: the genome (``None`` for the non-adapting model), its rendering, the
mode, the fitness figures of SPEC §4 and every grid and scenario setting, so that a record alone
says how to reproduce it.
"""

from __future__ import annotations

from dataclasses import asdict
from typing import Any

import numpy as np

import sim
from worker.settings import to_json_dict


def is_non_adapting(evaluation: sim.Evaluation) -> bool:
    """Whether the evaluation is of the non-adapting model (adaptation switched off)."""
    return evaluation.problem.adapt is sim.Adapt.NONE


def rendering(evaluation: sim.Evaluation, index: int) -> str:
    """Readable form of genome ``index`` (:data:`sim.genome.NON_ADAPTING` for the non-adapting
    model)."""
    if is_non_adapting(evaluation):
        return sim.genome.NON_ADAPTING
    return sim.genome.render(evaluation.genomes[index])


def records(evaluation: sim.Evaluation) -> list[dict[str, Any]]:
    """One JSON-ready record per genome of ``evaluation``, in order."""
    non_adapting = is_non_adapting(evaluation)
    problem = evaluation.problem
    starts = evaluation.grid.size
    successes = evaluation.success.reshape(len(evaluation.genomes), -1).sum(axis=1)
    result = []
    for i, genes in enumerate(evaluation.genomes):
        result.append(
            {
                "genome": None if non_adapting else [float(g) for g in genes],
                "rendering": rendering(evaluation, i),
                "mode": str(problem.mode),
                "adapt": str(problem.adapt),
                "success_rate": float(evaluation.success_rate[i]),
                "mean_recovery": float(evaluation.mean_recovery[i]),
                "recovery_unit": sim.Mode(problem.mode).recovery_unit,
                "successes": int(successes[i]),
                "starts": int(starts),
                "grid": _plain(asdict(evaluation.grid)),
                "scenario": to_json_dict(problem.scenario),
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
