"""``slipevo reproduce``: run the paper's experiments and write docs/REPRODUCTION.md.

The experiments are :mod:`clients.reproduce`; this module only parses the options, prints
progress on stderr and the report's path.
"""

from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from clients.reproduce import REPORT, full_config, quick_config, reproduce
from worker.run import Workers

FullOption = Annotated[
    bool,
    typer.Option(
        "--full",
        help="The paper's scale: 40×40 grid, t_max 100 s, population 50, 100 generations "
        "(hours). Default: the quick, reduced setting (minutes).",
    ),
]
OutDirOption = Annotated[
    Path,
    typer.Option(
        "--out-dir", file_okay=False, help="Where REPRODUCTION.md and reproduction/ are written."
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


def reproduce_command(
    full: FullOption = False,
    out_dir: OutDirOption = Path("docs"),
    workers: WorkersOption = None,
    seeds: SeedsOption = None,
) -> None:
    """Run the paper's experiments; write the report, its figures and results.json."""
    config = full_config(seeds or 3) if full else quick_config(seeds or 1)
    chosen = workers or (Workers.RAY if full else Workers.LOCAL)
    start = time.perf_counter()

    def log(line: str) -> None:
        print(f"[{time.perf_counter() - start:6.0f} s] {line}", file=sys.stderr, flush=True)

    command = _command(full, out_dir, chosen, seeds)
    results = reproduce(config, out_dir, workers=chosen, command=command, log=log)
    total = results.timings["total"]
    print(f"wrote {out_dir / REPORT} and {out_dir / 'reproduction'}/ in {total / 60:.1f} min")


def _command(full: bool, out_dir: Path, workers: Workers, seeds: int | None) -> str:
    """The command line equivalent to these options."""
    words = ["slipevo", "reproduce", *(["--full"] if full else [])]
    words += ["--out-dir", str(out_dir), "--workers", str(workers)]
    words += ["--seeds", str(seeds)] if seeds else []
    return shlex.join(words)


def register(app: typer.Typer) -> None:
    """Add ``reproduce`` to the app."""
    app.command("reproduce")(reproduce_command)
