"""A module's class or function named at import and imported when first used.

The client returns the service's schemas, whose modules take most of an import of the client
to build (pydantic collects each model's fields and evaluates their annotations as the class
is created). :mod:`clients.client` binds each name it uses at run time to a
:class:`Deferred` instead (its type checker sees the real imports, under ``TYPE_CHECKING``):
calling one, reading one of its attributes (``JobPublic.model_validate_json``) or
``isinstance(value, deferred)`` imports the module and goes to the real object, so the code
that uses the names reads as if they had been imported. A script that imports the client
pays for httpx and the client; its first call of a kind pays for that kind's schemas.
"""

from __future__ import annotations

import importlib
from typing import Any


class Deferred:
    """``module``'s attribute ``name`` (a class or a function), imported on first use."""

    __slots__ = ("module", "name")

    def __init__(self, module: str, name: str) -> None:
        self.module = module
        self.name = name

    def resolve(self) -> Any:
        """The object itself (its module imported once; later calls find it in sys.modules)."""
        return getattr(importlib.import_module(self.module), self.name)

    def __getattr__(self, attribute: str) -> Any:
        if attribute.startswith("__"):  # copy, pickle and the like probe dunders: not ours
            raise AttributeError(attribute)
        return getattr(self.resolve(), attribute)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.resolve()(*args, **kwargs)

    def __instancecheck__(self, value: object) -> bool:
        return isinstance(value, self.resolve())

    def __repr__(self) -> str:
        return f"<deferred {self.module}.{self.name}>"


def deferred(module: str, *names: str) -> tuple[Deferred, ...]:
    """One :class:`Deferred` per name of ``module``, in order (to unpack into the names)."""
    return tuple(Deferred(module, name) for name in names)
