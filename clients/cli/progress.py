"""The generation progress display shared by ``slipevo evolve`` and ``slipevo watch``.

On a terminal: a rich progress bar with the generation, the figures and an ETA. Otherwise
(a pipe, a log file): one line per generation, so that logs stay readable.
"""

from __future__ import annotations

import time

from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)


def figures_text(
    best_success_rate: float, best_mean_recovery: float, mean_success_rate: float,
    mean_mean_recovery: float,
) -> str:  # fmt: skip
    """``best 12.50% / 87.31  mean 4.10% / 95.02`` (success rate % / mean recovery)."""
    return (
        f"best {best_success_rate:.2f}% / {best_mean_recovery:.2f}  "
        f"mean {mean_success_rate:.2f}% / {mean_mean_recovery:.2f}"
    )


class GenerationProgress:
    """A context manager; call :meth:`show` whenever a generation is done."""

    def __init__(self, console: Console | None = None) -> None:
        self.console = console or Console(stderr=True, highlight=False, soft_wrap=True)
        self.started = time.perf_counter()
        self.printed = -1
        self.bar: Progress | None = None
        self.task: TaskID | None = None
        if self.console.is_terminal:
            self.bar = Progress(
                TextColumn("gen {task.completed}/{task.total}"),
                BarColumn(),
                TextColumn("{task.fields[figures]}"),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                console=self.console,
            )

    def __enter__(self) -> GenerationProgress:
        if self.bar is not None:
            self.bar.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.stop()

    def show(self, done: int, total: int, figures: str, *, label: str = "generation") -> None:
        """``done`` of ``total`` generations; a line is printed once per new ``done``."""
        if self.bar is not None:
            if self.task is None:
                self.task = self.bar.add_task("run", total=total, completed=0, figures="")
            self.bar.update(self.task, total=total, completed=done, figures=figures)
            return
        if done == self.printed:
            return
        self.printed = done
        elapsed = time.perf_counter() - self.started
        line = f"{label} {done}/{total}"
        self.console.print(f"{line}  {figures}  ({elapsed:.1f} s)" if figures else line)
