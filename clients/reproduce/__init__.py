"""Reproduce the experiments of Walker & Hauser 2019 on slipevo (``slipevo reproduce``).

:func:`reproduce` runs every part below with one :class:`Config`, writes the figures as PNG into
``OUT/reproduction/``, the raw numbers as ``OUT/reproduction/results.json`` and the report
``OUT/REPRODUCTION.md`` (paper claim | paper | slipevo | verdict | where), and returns the results.

Modules: :mod:`~clients.reproduce.experiments` (the configuration and the parts: baseline,
evolution, maps, ablation, trajectories, step, step sweep), :mod:`~clients.reproduce.claims`
(each of the paper's findings against slipevo's numbers) and :mod:`~clients.reproduce.report`
(the Markdown).
"""

from __future__ import annotations

import json
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from clients.reproduce.claims import claims
from clients.reproduce.experiments import (
    FIGURES,
    REPORT,
    Config,
    Log,
    Timings,
    full_config,
    machine,
    quick_config,
    run_experiments,
)
from clients.reproduce.report import report
from clients.reproduce.results import ClaimId, Reproduction
from worker.run import Workers

__all__ = [
    "FIGURES",
    "REPORT",
    "ClaimId",
    "Config",
    "Reproduction",
    "full_config",
    "quick_config",
    "reproduce",
]


def reproduce(
    config: Config,
    out_dir: Path,
    *,
    workers: Workers | str = Workers.LOCAL,
    command: str = "slipevo reproduce",
    log: Log = lambda line: None,
) -> Reproduction:
    """Run everything, write the figures, results.json and the report; the results."""
    folder = Path(out_dir) / FIGURES
    folder.mkdir(parents=True, exist_ok=True)
    timings = Timings()
    header: dict[str, Any] = {
        "setting": config.setting,
        "config": config.to_dict(),
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": machine(),
        "workers": str(Workers(workers)),
        "command": command,
    }
    start = time.perf_counter()
    parts = run_experiments(config, Workers(workers), folder, timings, log)
    total = {**timings.parts, "total": time.perf_counter() - start}
    results = Reproduction(**header, **parts, timings=total)
    results = results.model_copy(update={"claims": claims(results)})
    document = results.model_dump(mode="json")
    (folder / "results.json").write_text(json.dumps(document, indent=1) + "\n")
    (Path(out_dir) / REPORT).write_text(report(results))
    return results
