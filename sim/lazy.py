"""Names a package imports from its modules when first used (PEP 562), so that importing the
package loads only what it declares itself: ``sim`` its kernel, ``worker.analyses`` its results
and runs, ``worker.plots`` Matplotlib."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping


def lazy_names(
    package: str, names: Mapping[str, str]
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of the module ``package``: a name of ``names``
    (name -> the module that defines it) is imported from its module on first use and kept in
    the package; any other unknown name is an AttributeError."""
    namespace = vars(sys.modules[package])

    def getattr_(name: str) -> object:
        module = names.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def dir_() -> list[str]:
        return sorted({*namespace, *names})

    return getattr_, dir_
