"""Reproduce the experiments of Walker & Hauser 2019 on slipevo (``slipevo reproduce``).

:func:`reproduce` runs the protocol (:mod:`~clients.reproduce.protocol`) with one
:class:`Config`: every GA run checkpointed in the results folder's ``runs/`` (finished runs are
read back, unfinished ones resumed, :mod:`~clients.reproduce.runs`), each mode's top three rule
sets (:mod:`~clients.reproduce.evolution`), the analyses of them
(:mod:`~clients.reproduce.experiments`) and the robustness experiment
(:mod:`~clients.reproduce.robustness`). It writes the figures as PNG and the raw numbers as
``results.json`` into the results folder, the report (paper claim | paper | slipevo | verdict |
where; :mod:`~clients.reproduce.report`, the claims :mod:`~clients.reproduce.claims`) where
:class:`Output` says, and returns the results.
"""

from __future__ import annotations

import json
import time
from datetime import UTC, datetime
from typing import Any

from clients.reproduce.claims import claims
from clients.reproduce.executors import Executor, LocalExecutor
from clients.reproduce.experiments import Config, Timings, full_config, machine, quick_config
from clients.reproduce.output import Output, default_output
from clients.reproduce.protocol import Run, run_experiments
from clients.reproduce.report import report
from clients.reproduce.results import ClaimId, Reproduction
from clients.reproduce.runs import ForeignCheckpointError, Limit, Log, RunsFolder, StoppedError
from worker.run import Workers

__all__ = [
    "ClaimId",
    "Config",
    "Executor",
    "ForeignCheckpointError",
    "Output",
    "Reproduction",
    "StoppedError",
    "default_output",
    "full_config",
    "quick_config",
    "reproduce",
]


def reproduce(
    config: Config,
    out: Output,
    *,
    workers: Workers | str = Workers.LOCAL,
    command: str = "slipevo reproduce",
    max_generations: int | None = None,
    commit: bool = False,
    log: Log = lambda line: None,
    executor: Executor | None = None,
) -> Reproduction:
    """Run the protocol, write the figures, results.json and the report; the results.

    executor: where the GA runs and analyses execute (:mod:`clients.reproduce.executors`;
    default: a :class:`LocalExecutor` of ``workers``, ``max_generations`` and ``commit``, which
    are its options only). max_generations: at most this many GA generations now (None: no
    limit); when they run out :class:`StoppedError` is raised with every run checkpointed, and
    nothing else is written. commit: git-commit each run's files as it goes
    (:class:`~clients.reproduce.runs.RunsFolder`).
    """
    out.folder.mkdir(parents=True, exist_ok=True)
    out.report.parent.mkdir(parents=True, exist_ok=True)
    if executor is None:
        folder = RunsFolder(out.runs, commit=commit, log=log)
        executor = LocalExecutor(Workers(workers), folder, Limit(max_generations))
    elif max_generations is not None or commit:
        raise ValueError("max_generations and commit are options of the local executor")
    timings = Timings()
    header: dict[str, Any] = {
        "setting": config.setting,
        "config": config.to_dict(),
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": machine(),
        "workers": executor.label,
        "command": command,
    }
    start = time.perf_counter()
    run = Run(executor, out, log)
    parts = run_experiments(config, run, timings)
    total = {**timings.parts, "total": time.perf_counter() - start}
    results = Reproduction(**header, **parts, timings=total)
    results = results.model_copy(update={"claims": claims(results)})
    document = results.model_dump(mode="json")
    out.results.write_text(json.dumps(document, indent=1) + "\n")
    out.report.write_text(report(results))
    return results
