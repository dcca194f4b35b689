"""``wobble``: a made-up analysis kind, the whole of it in this one module (as it would be in
``worker/analyses/wobble.py``) — tests/worker/test_analysis_kinds.py puts this folder on the
package's path and sees the kind everywhere the real ones are. It counts the grid's starts and
runs nothing."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import Field

from worker.analyses.spec import Analysis, AnalysisResultBase, AnalysisSpec, common_fields

if TYPE_CHECKING:
    from worker.runners import LaneRunner


class WobbleResult(AnalysisResultBase):
    """The number of starts of the grid."""

    kind: Literal["wobble"]
    starts: int = Field(description="the grid's starts")


def run(spec: AnalysisSpec, runner: LaneRunner | None) -> WobbleResult:
    """Count the starts (no lane runs)."""
    return WobbleResult(**common_fields(spec), starts=spec.grid.size)


def batches(spec: AnalysisSpec) -> list[int]:
    """One batch of one lane per start (its budget)."""
    return [spec.grid.size]


ANALYSIS = Analysis(result=WobbleResult, run=run, batches=batches)
