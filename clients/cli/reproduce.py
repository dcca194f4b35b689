"""``slipevo reproduce``: run the paper's protocol and write its report.

The protocol is :mod:`clients.reproduce`; this module only parses the options, prints progress
on stderr and the report's path. Every GA run is checkpointed in ``OUT_DIR/runs/`` after every
generation: a rerun skips finished runs and resumes unfinished ones.
"""

from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from worker.run import Workers

#: The exit status when ``--max-generations`` stopped the protocol (EX_TEMPFAIL: run again).
STOPPED_EXIT = 75

FullOption = Annotated[
    bool,
    typer.Option(
        "--full",
        help="The paper's scale: 40×40 grid, t_max 100 s, population 50, 100 generations, and "
        "the robustness experiment (hours for the GA runs; the committed runs in "
        "docs/reproduction/full/runs/ are reused). Default: the quick, reduced setting (minutes).",
    ),
]
OutDirOption = Annotated[
    Path | None,
    typer.Option(
        "--out-dir",
        file_okay=False,
        show_default="docs/reproduction/quick, or docs/reproduction/full with --full",
        help="The results folder: figures, results.json and the GA runs' checkpoints (runs/).",
    ),
]
ReportOption = Annotated[
    Path | None,
    typer.Option(
        "--report",
        dir_okay=False,
        show_default="docs/REPRODUCTION_QUICK.md, or docs/REPRODUCTION.md with --full; "
        "OUT_DIR/REPRODUCTION.md with --out-dir",
        help="The Markdown report to write.",
    ),
]
WorkersOption = Annotated[
    Workers | None,
    typer.Option(
        "--workers",
        case_sensitive=False,
        show_default="local, or ray with --full",
        help="local: this process; ray: the cluster at RAY_ADDRESS, or a local one.",
    ),
]
SeedsOption = Annotated[
    int | None,
    typer.Option(
        "--seeds",
        min=1,
        show_default="1, or 3 with --full",
        help="GA runs (seeds 1…N) per mode and criterion.",
    ),
]
MaxGenerationsOption = Annotated[
    int | None,
    typer.Option(
        "--max-generations",
        min=0,
        help="Evaluate at most this many GA generations now, then stop (exit status 75) with "
        "every run checkpointed; run again to continue. When it stops during the robustness "
        "experiment's runs, the report is written without the unfinished ones.",
    ),
]
CommitOption = Annotated[
    bool,
    typer.Option(
        "--commit",
        help="git-commit each run's files in OUT_DIR/runs/ as it goes (at most every 10 min "
        "during a run, when it finishes or stops), so that the work survives the machine.",
    ),
]


def reproduce_command(
    full: FullOption = False,
    out_dir: OutDirOption = None,
    report: ReportOption = None,
    workers: WorkersOption = None,
    seeds: SeedsOption = None,
    max_generations: MaxGenerationsOption = None,
    commit: CommitOption = False,
) -> None:
    """Run the paper's protocol (resumable); write the report, its figures and results.json."""
    from clients.reproduce import (  # Matplotlib: only for the command that draws the report
        ForeignCheckpointError,
        Output,
        StoppedError,
        default_output,
        full_config,
        quick_config,
        reproduce,
    )

    config = full_config(seeds or 3) if full else quick_config(seeds or 1)
    chosen = workers or (Workers.RAY if full else Workers.LOCAL)
    out = default_output(full) if out_dir is None else Output.at(out_dir)
    out = out if report is None else Output(out.folder, report)
    start = time.perf_counter()

    def log(line: str) -> None:
        print(f"[{time.perf_counter() - start:6.0f} s] {line}", file=sys.stderr, flush=True)

    command = _command(full, out_dir, report, chosen, seeds)
    try:
        results = reproduce(
            config, out, workers=chosen, command=command, max_generations=max_generations,
            commit=commit, log=log,
        )  # fmt: skip
    except StoppedError as stop:
        print(f"{stop}; the runs are checkpointed in {out.runs}/: run again to continue")
        raise typer.Exit(STOPPED_EXIT) from None
    except KeyboardInterrupt:
        print(f"interrupted; the runs are checkpointed in {out.runs}/: run again to resume")
        raise typer.Exit(130) from None
    except ForeignCheckpointError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise typer.Exit(1) from None
    total = results.timings["total"]
    print(f"wrote {out.report} and {out.folder}/ in {total / 60:.1f} min")
    if results.unfinished:
        print(f"unfinished (the generation limit): {', '.join(results.unfinished)}; run again")
        raise typer.Exit(STOPPED_EXIT)


def _command(
    full: bool, out_dir: Path | None, report: Path | None, workers: Workers, seeds: int | None
) -> str:
    """The command line equivalent to these options (the defaults left out)."""
    words = ["slipevo", "reproduce", *(["--full"] if full else [])]
    words += ["--out-dir", str(out_dir)] if out_dir is not None else []
    words += ["--report", str(report)] if report is not None else []
    words += ["--workers", str(workers)]
    words += ["--seeds", str(seeds)] if seeds else []
    return shlex.join(words)


def register(app: typer.Typer) -> None:
    """Add ``reproduce`` to the app."""
    app.command("reproduce")(reproduce_command)
