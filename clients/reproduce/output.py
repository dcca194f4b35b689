"""Where a reproduction writes: its results folder (figures, ``results.json``, ``runs/``) and
its report, which links the figures by paths relative to itself.

The defaults (:func:`default_output`): the quick setting writes ``docs/REPRODUCTION_QUICK.md``
with ``docs/reproduction/quick/``; the paper-scale one (``--full``) ``docs/REPRODUCTION.md``
with ``docs/reproduction/full/`` (whose ``runs/`` holds the committed paper-scale GA runs).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib import image

REPORT = "REPRODUCTION.md"  # the report's name when only a folder is given
RUNS = "runs"  # the GA runs' folder inside the results folder
RESULTS = "results.json"


@dataclass(frozen=True)
class Output:
    """folder: the results folder (figures, results.json, runs/); report: the Markdown file."""

    folder: Path
    report: Path

    @classmethod
    def at(cls, folder: Path, report: Path | None = None) -> Output:
        """``folder`` with the report ``report`` (default: ``folder/REPRODUCTION.md``)."""
        return cls(Path(folder), Path(report) if report is not None else Path(folder) / REPORT)

    @property
    def runs(self) -> Path:
        """The GA runs' folder."""
        return self.folder / RUNS

    @property
    def results(self) -> Path:
        return self.folder / RESULTS

    def link(self, path: Path) -> str:
        """``path`` relative to the report's folder, with forward slashes."""
        return Path(os.path.relpath(path, self.report.parent)).as_posix()

    def save(self, name: str, png: bytes) -> str:
        """Write ``png`` as ``folder/name``; its link from the report."""
        self.folder.mkdir(parents=True, exist_ok=True)
        (self.folder / name).write_bytes(png)
        return self.link(self.folder / name)

    def stack(self, name: str, links: list[str]) -> str:
        """The PNGs at ``links`` (from the report) one above the other as ``name``; its link."""
        pixels = [image.imread(self.report.parent / link) for link in links]
        widest = max(p.shape[1] for p in pixels)
        padded = [_pad(p, widest) for p in pixels]
        image.imsave(self.folder / name, np.concatenate(padded, axis=0))
        return self.link(self.folder / name)


def _pad(pixels: np.ndarray, width: int) -> np.ndarray:
    """``pixels`` (H × W × C) padded on the right with white to ``width`` columns."""
    extra = width - pixels.shape[1]
    if not extra:
        return pixels
    pad = np.ones((pixels.shape[0], extra, pixels.shape[2]), dtype=pixels.dtype)
    return np.concatenate([pixels, pad], axis=1)


def default_output(full: bool) -> Output:
    """The default results folder and report of the quick (``full=False``) or full setting."""
    if full:
        return Output(Path("docs/reproduction/full"), Path("docs/REPRODUCTION.md"))
    return Output(Path("docs/reproduction/quick"), Path("docs/REPRODUCTION_QUICK.md"))
