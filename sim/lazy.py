"""Names a module imports when first used, each written once: in its ``if TYPE_CHECKING:``
block, which the type checker reads as plain imports and this module reads as the table.

The slipevo packages import little on their own so that the client, the CLI's ``--help`` and
the API stay light (``sim`` loads no kernel, ``worker.plots`` no Matplotlib, ``clients.client``
no schema). Two ways to bind the names of such a block:

- :func:`lazy_names`, for a package: its ``__getattr__`` and ``__dir__`` (PEP 562), so that
  ``sim.evaluate`` imports :mod:`sim.evaluation` on first use. A name the package offers is
  imported as ``name as name`` (PEP 484's re-export, which mypy reads the same way);
- :func:`deferred_names`, for a module that uses the names in its own code
  (:mod:`clients.client`): a :class:`Deferred` per name, which imports its module when it is
  called, an attribute is read or it is the class of an ``isinstance``.

Why not the ``lazy_loader`` package: its names live in a ``.pyi`` stub beside the package, which
the type checker reads *instead of* the package (so whatever the package defines itself would
be declared twice), and it binds no proxies for a module's own code. This module imports only
the standard library, so every layer (the client too) can use it.
"""

from __future__ import annotations

import ast
import importlib
import sys
from collections.abc import Callable
from typing import Any, NamedTuple


class LazyName(NamedTuple):
    """Where a name of a ``TYPE_CHECKING`` block comes from: ``module``'s attribute
    ``attribute``, or the module itself when ``attribute`` is None (a package's submodule,
    ``from package import sub``)."""

    module: str
    attribute: str | None

    def load(self) -> Any:
        """The object (its module imported once; later calls find it in sys.modules)."""
        module = importlib.import_module(self.module)
        return module if self.attribute is None else getattr(module, self.attribute)


def type_checking_imports(module: str, *, exported: bool = False) -> dict[str, LazyName]:
    """The names imported by the top-level ``if TYPE_CHECKING:`` blocks of ``module``'s source
    (``from ... import``, absolute), name -> where it comes from; with ``exported``, only those
    imported as ``name as name``."""
    namespace = sys.modules[module]
    source = namespace.__loader__.get_source(module)  # type: ignore[union-attr]
    names: dict[str, LazyName] = {}
    for block in ast.parse(source).body:
        if isinstance(block, ast.If) and _is_type_checking(block.test):
            for statement in block.body:
                names.update(_imported(module, statement, exported))
    return names


def _is_type_checking(test: ast.expr) -> bool:
    """Whether ``test`` is ``TYPE_CHECKING`` or ``typing.TYPE_CHECKING``."""
    name = test.attr if isinstance(test, ast.Attribute) else getattr(test, "id", None)
    return name == "TYPE_CHECKING"


def _imported(module: str, statement: ast.stmt, exported: bool) -> dict[str, LazyName]:
    """The names of one import statement (``from module import sub``: the submodule)."""
    if not isinstance(statement, ast.ImportFrom) or not statement.module or statement.level:
        return {}
    return {
        alias.asname or alias.name: (
            LazyName(f"{module}.{alias.name}", None)
            if statement.module == module
            else LazyName(statement.module, alias.name)
        )
        for alias in statement.names
        if not exported or alias.asname == alias.name
    }


def lazy_names(package: str) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of ``package``: a name its ``TYPE_CHECKING`` block
    re-exports (``name as name``) is imported from its module on first use and kept in the
    package; any other unknown name is an AttributeError."""
    names = type_checking_imports(package, exported=True)
    namespace = vars(sys.modules[package])

    def getattr_(name: str) -> object:
        if name not in names:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = namespace[name] = names[name].load()
        return value

    def dir_() -> list[str]:
        return sorted({*namespace, *names})

    return getattr_, dir_


class Deferred:
    """``module``'s attribute ``name`` (a class or a function), imported on first use: calling
    it, reading one of its attributes (``JobPublic.model_validate_json``) or
    ``isinstance(value, deferred)`` imports the module and goes to the real object."""

    __slots__ = ("source",)

    def __init__(self, source: LazyName) -> None:
        self.source = source

    def resolve(self) -> Any:
        """The object itself."""
        return self.source.load()

    def __getattr__(self, attribute: str) -> Any:
        if attribute.startswith("__"):  # copy, pickle and the like probe dunders: not ours
            raise AttributeError(attribute)
        return getattr(self.resolve(), attribute)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.resolve()(*args, **kwargs)

    def __instancecheck__(self, value: object) -> bool:
        return isinstance(value, self.resolve())

    def __repr__(self) -> str:
        return f"<deferred {self.source.module}.{self.source.attribute}>"


def deferred_names(module: str) -> dict[str, Deferred]:
    """A :class:`Deferred` for each name ``module``'s ``TYPE_CHECKING`` block imports (to put
    into its namespace: ``globals().update(deferred_names(__name__))``)."""
    return {name: Deferred(source) for name, source in type_checking_imports(module).items()}
