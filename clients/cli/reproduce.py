"""``slipevo reproduce``: run the paper's protocol and write its report.

The protocol is :mod:`clients.reproduce`; this module only parses the options, prints progress
on stderr and the report's path. Every GA run is checkpointed in ``OUT_DIR/runs/`` after every
generation: a rerun skips finished runs and resumes unfinished ones. With ``--url`` the GA runs
are one study on that job service and the analyses its analysis jobs
(:mod:`clients.reproduce.service`): a rerun finds the same study and follows it.
"""

from __future__ import annotations

import json
import shlex
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from clients.cli.remote import API_ERROR, SERVER_PANEL, TokenOption, connect
from service.cli.errors import fail
from worker.run import Workers

if TYPE_CHECKING:
    from clients.reproduce import Config, Output, Reproduction
    from service.schemas.studies import StudyPublic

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
ServiceUrlOption = Annotated[
    str | None,
    typer.Option(
        "--url",
        show_default="none: run here",
        help="Run the GA runs as one study and the analyses as analysis jobs on the job service "
        "at this URL (its workers, its Ray cluster); a rerun finds the same study and follows it. "
        "Not with --workers, --max-generations or --commit.",
        rich_help_panel=SERVER_PANEL,
    ),
]
ConfigOption = Annotated[
    Path | None,
    typer.Option(
        "--config",
        exists=True,
        dir_okay=False,
        help="The reproduction's settings as JSON (the fields of clients.reproduce.Config, or a "
        "results.json, whose config is used) instead of the quick or --full setting; needs "
        "--out-dir, not with --full or --seeds.",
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
    url: ServiceUrlOption = None,
    token: TokenOption = None,
    config_file: ConfigOption = None,
) -> None:
    """Run the paper's protocol (resumable); write the report, its figures and results.json."""
    if url is not None:
        _only_local(workers, max_generations, commit)
    from clients.reproduce import (  # Matplotlib: only for the command that draws the report
        ForeignCheckpointError,
        Output,
        StoppedError,
        default_output,
        full_config,
        quick_config,
        reproduce,
    )

    if config_file is not None:
        config = _config(config_file, full, seeds, out_dir)
    else:
        config = full_config(seeds or 3) if full else quick_config(seeds or 1)
    chosen = workers or (Workers.RAY if full else Workers.LOCAL)
    out = default_output(full) if out_dir is None else Output.at(out_dir)
    out = out if report is None else Output(out.folder, report)
    start = time.perf_counter()

    def log(line: str) -> None:
        print(f"[{time.perf_counter() - start:6.0f} s] {line}", file=sys.stderr, flush=True)

    command = _command(full, out_dir, report, None if url else chosen, seeds, url, config_file)
    try:
        if url is None:
            results = reproduce(
                config, out, workers=chosen, command=command, max_generations=max_generations,
                commit=commit, log=log,
            )  # fmt: skip
        else:
            results = _on_service(config, out, command, url, token, log)
    except StoppedError as stop:
        print(f"{stop}; the runs are checkpointed in {out.runs}/: run again to continue")
        raise typer.Exit(STOPPED_EXIT) from None
    except KeyboardInterrupt:
        where = "the service goes on with them" if url else f"they are checkpointed in {out.runs}/"
        print(f"interrupted; {where}: run again to resume")
        raise typer.Exit(130) from None
    except ForeignCheckpointError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise typer.Exit(1) from None
    total = results.timings["total"]
    print(f"wrote {out.report} and {out.folder}/ in {total / 60:.1f} min")
    if results.unfinished:
        print(f"unfinished (the generation limit): {', '.join(results.unfinished)}; run again")
        raise typer.Exit(STOPPED_EXIT)


def _config(path: Path, full: bool, seeds: int | None, out_dir: Path | None) -> Config:
    """The settings in ``path`` (see ``--config``), or a usage error naming what is wrong."""
    from clients.reproduce import Config

    if full or seeds is not None or out_dir is None:
        fail("--config takes the settings from its file: give --out-dir, not --full or --seeds")
    try:
        data = json.loads(path.read_text())
        return Config.from_dict(data.get("config", data))
    except (ValueError, AttributeError) as exc:
        fail(f"--config {path}: not a reproduction's settings: {exc}")


def _only_local(workers: Workers | None, max_generations: int | None, commit: bool) -> None:
    """A usage error for the options of a local reproduction given with ``--url``."""
    given = [("--workers", workers is not None), ("--max-generations", max_generations is not None),
             ("--commit", commit)]  # fmt: skip
    if names := [name for name, on in given if on]:
        fail(f"--url runs the protocol on the service; {', '.join(names)}: only without --url")


def _on_service(
    config: Config, out: Output, command: str, url: str, token: str | None,
    log: Callable[[str], None],
) -> Reproduction:  # fmt: skip
    """The reproduction with its GA runs and analyses on the service at ``url``, the study
    followed with a progress bar; a job that did not succeed ends the command (exit 1)."""
    from clients.reproduce import reproduce
    from clients.reproduce.service import ServiceExecutor, ServiceRunError

    with connect(url, token) as client:
        name = f"slipevo reproduce {config.setting}, seeds {', '.join(map(str, config.seeds))}"
        executor = ServiceExecutor(client, name, out.runs, progress=_study_progress, log=log)
        try:
            return reproduce(config, out, command=command, log=log, executor=executor)
        except ServiceRunError as exc:
            fail(str(exc), API_ERROR)


@contextmanager
def _study_progress() -> Iterator[Callable[[StudyPublic], None]]:
    """A progress bar (a line per change off a terminal) of a study's generations."""
    from clients.cli.progress import GenerationProgress
    from service.records import JobStatus

    with GenerationProgress() as view:

        def show(study: StudyPublic) -> None:
            done = study.counts[JobStatus.SUCCEEDED]
            figures = f"{done}/{study.variants} GA runs done, {study.status}"
            view.show(study.progress.generation, study.progress.total, figures,
                      label="study generation")  # fmt: skip

        yield show


def _command(
    full: bool, out_dir: Path | None, report: Path | None, workers: Workers | None,
    seeds: int | None, url: str | None, config: Path | None = None,
) -> str:  # fmt: skip
    """The command line equivalent to these options (the defaults left out)."""
    words = ["slipevo", "reproduce", *(["--full"] if full else [])]
    words += ["--out-dir", str(out_dir)] if out_dir is not None else []
    words += ["--report", str(report)] if report is not None else []
    words += ["--workers", str(workers)] if workers is not None else []
    words += ["--seeds", str(seeds)] if seeds else []
    words += ["--config", str(config)] if config is not None else []
    words += ["--url", url] if url is not None else []
    return shlex.join(words)


def register(app: typer.Typer) -> None:
    """Add ``reproduce`` to the app."""
    app.command("reproduce")(reproduce_command)
