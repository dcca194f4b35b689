"""The one registry of the analysis kinds: each kind's module's ``ANALYSIS`` (an
:class:`~worker.analyses.spec.Analysis`), by its :class:`~worker.analyses.kinds.AnalysisKind`.
The runs, budgets, the spec's options and the service's job kinds read :data:`ANALYSES`; the
service's responses and stored results parse with :data:`AnalysisResult`, the union of the
kinds' result models.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Annotated, Any, Union

from pydantic import ConfigDict, Field, TypeAdapter

from worker.analyses.kinds import AnalysisKind
from worker.analyses.spec import OPTIONS, Analysis, AnalysisResultBase, AnalysisSpec

if TYPE_CHECKING:
    from worker.runners import LaneRunner


def _analysis(kind: AnalysisKind) -> Analysis[Any]:
    """The ``ANALYSIS`` of ``kind``'s module; TypeError when its result is of another kind."""
    analysis: Analysis[Any] = importlib.import_module(f"{__package__}.{kind}").ANALYSIS
    if analysis.kind != kind:
        raise TypeError(f"the result of module {kind!r} is of kind {analysis.kind!r}")
    return analysis


#: Every analysis kind, declared once in its module, in :class:`AnalysisKind`'s order.
ANALYSES: dict[AnalysisKind, Analysis[Any]] = {kind: _analysis(kind) for kind in AnalysisKind}
_OWNERLESS = sorted(o.kind for o in OPTIONS.values() if o.kind not in ANALYSES)
if _OWNERLESS:
    raise TypeError(f"spec options of no analysis kind: {_OWNERLESS}")

if TYPE_CHECKING:  # a union made at run time; the type checker knows its members' base
    AnalysisResult = AnalysisResultBase
else:
    #: The result of one analysis, by its ``kind``: one of the kinds' result models.
    AnalysisResult = Annotated[
        Union[tuple(analysis.result for analysis in ANALYSES.values())],  # noqa: UP007
        Field(discriminator="kind"),
    ]
#: Parses and dumps :data:`AnalysisResult` (e.g. ``ANALYSIS_RESULT.validate_python(stored)``).
ANALYSIS_RESULT: TypeAdapter[AnalysisResult] = TypeAdapter(
    AnalysisResult, config=ConfigDict(defer_build=True)
)


def analysis_result(data: Any) -> AnalysisResult:
    """``data`` (a stored or written result, or a model) as its typed result; pydantic's
    ValidationError (a ValueError) when it is not one."""
    return ANALYSIS_RESULT.validate_python(data)


def run_analysis(spec: AnalysisSpec, runner: LaneRunner) -> AnalysisResult:
    """Run ``spec``; its result (see :mod:`worker.analyses`)."""
    result: AnalysisResult = ANALYSES[spec.kind].run(spec, runner)
    return result
