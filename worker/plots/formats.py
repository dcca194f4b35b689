"""The output formats of a figure (:func:`worker.plots.common.render`), declared apart from the
drawing modules, which import Matplotlib, so that the API and the client name them for free."""

from __future__ import annotations

from enum import StrEnum


class PlotFormat(StrEnum):
    """Output formats of :func:`render`."""

    PNG = "png"
    SVG = "svg"
