"""Analyses of one rule set: the figures of the paper, computed by the kernel.

An analysis is an :class:`AnalysisSpec` (:mod:`worker.analyses.spec`, with what every kind
shares); :func:`run_analysis` runs it and returns its typed result (:data:`AnalysisResult`; its
JSON, ``model_dump(mode="json")``, is what the service stores and serves, and
:func:`analysis_result` parses it back).

Each kind is one module of this package, named as the kind (e.g. :mod:`~.stability_map`,
paper Fig. 2 and 10; its docstring says what it computes and which figures of the paper it
makes). The module declares all of it: its result model (a subclass of
:class:`AnalysisResultBase` whose ``kind`` is ``Literal["<module name>"]``), its run, its work
budget (the lanes of its runner batches), as its ``ANALYSIS`` (an
:class:`~worker.analyses.spec.Analysis`); a spec option only it takes is declared beside the
spec's fields (:data:`~worker.analyses.spec.OPTIONS`). Everything else follows from the
modules: :class:`AnalysisKind` lists them (:mod:`worker.analyses.kinds`), :data:`ANALYSES`
holds their ``ANALYSIS`` and :data:`AnalysisResult` is the union of their results
(:mod:`worker.analyses.registry`); the service makes one job kind of each
(:mod:`service.store.analyses`) and its request's option rules follow the options
(:mod:`service.schemas.analyses`); a kind's figure is drawn by :mod:`worker.plots` (which
imports this package, never the other way round).

Importing this package imports none of its modules; each name below is imported from its
module when first used (PEP 562, :func:`sim.lazy.lazy_names`): :class:`AnalysisKind` lists the
package's folder (the CLI's options need no more), the others load pydantic and the models.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from sim.lazy import lazy_names

if TYPE_CHECKING:  # the names of the package (name as name), each imported when first used
    from worker.analyses.kinds import AnalysisKind as AnalysisKind
    from worker.analyses.registry import ANALYSES as ANALYSES
    from worker.analyses.registry import ANALYSIS_RESULT as ANALYSIS_RESULT
    from worker.analyses.registry import AnalysisResult as AnalysisResult
    from worker.analyses.registry import analysis_result as analysis_result
    from worker.analyses.registry import run_analysis as run_analysis
    from worker.analyses.spec import NON_ADAPTING as NON_ADAPTING
    from worker.analyses.spec import Analysis as Analysis
    from worker.analyses.spec import AnalysisResultBase as AnalysisResultBase
    from worker.analyses.spec import AnalysisSpec as AnalysisSpec
    from worker.analyses.spec import GridValues as GridValues
    from worker.analyses.spec import analysed_scenario as analysed_scenario
else:
    __getattr__, __dir__ = lazy_names(__name__)
