"""The analysis kinds, read from the package: every module of :mod:`worker.analyses` but the
shared ones (:data:`SHARED_MODULES`) is one kind, its name the kind's value (see
:mod:`worker.analyses` for what a kind module declares), listed in the order of
:func:`kind_names`.

:class:`AnalysisKind` is made from the modules' names alone, without importing them, so the
CLI's options (``slipevo analyze KIND``) and the request's enum cost no more than listing the
package's folder. The rest of a kind is read from its module by :mod:`worker.analyses.registry`.
"""

from __future__ import annotations

import pkgutil
import sys
from enum import StrEnum
from typing import TYPE_CHECKING

#: The modules of :mod:`worker.analyses` that every kind shares (each other module is a kind).
SHARED_MODULES = frozenset({"kinds", "registry", "spec"})
#: The order in which the API (its enum, its errors) and the CLI have listed the first kinds,
#: the order they were added in. It registers nothing: any other kind module follows them, in
#: name order, and a name here without its module is an error.
LISTED_FIRST = ("stability_map", "step_sweep", "ablation", "trajectory")


def kind_names() -> tuple[str, ...]:
    """The analysis kinds: the modules of :mod:`worker.analyses` (every folder of its
    ``__path__``) other than :data:`SHARED_MODULES`, :data:`LISTED_FIRST` first and then by
    name; ImportError when a kind of :data:`LISTED_FIRST` has no module."""
    package = sys.modules[__name__.rpartition(".")[0]]
    modules = {module.name for module in pkgutil.iter_modules(package.__path__)}
    kinds = modules - SHARED_MODULES
    if missing := set(LISTED_FIRST) - kinds:
        raise ImportError(f"no module for the analysis kinds {sorted(missing)}")
    return (*LISTED_FIRST, *sorted(kinds - set(LISTED_FIRST)))


if TYPE_CHECKING:

    class AnalysisKind(StrEnum):
        """What an analysis computes: one member per kind module (made at import)."""

else:
    AnalysisKind = StrEnum(
        "AnalysisKind", [(name.upper(), name) for name in kind_names()], module=__name__
    )
    AnalysisKind.__doc__ = "What an analysis computes (see :mod:`worker.analyses`)."
