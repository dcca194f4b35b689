"""The project's own modules import one another without a circle, and each layer only downward
(sim ← worker ← service ← clients; benchmarks on top).

The graph is read from the sources with :mod:`ast`, not by importing them: every ``import`` and
``from … import`` anywhere in a module counts — inside functions and under ``TYPE_CHECKING``
too, and a package's ``__init__.pyi`` stub as its ``__init__``'s — as does
``importlib.import_module("literal")``. One node per module (a package is its ``__init__``):

- ``import a.b.c`` imports ``a.b.c``;
- ``from a.b import c`` imports ``a.b.c`` when that is a module, else ``a.b`` (``c`` is a name
  defined there);
- relative imports are resolved against the importing module's package;
- importing ``a.b.c`` runs ``a`` and ``a.b`` first, but a parent package never counts as
  imported by its submodules (it is always loaded before them), while a package's ``__init__``
  importing its submodules counts as any other import.

A circle is a strongly connected component of more than one module (or a module importing
itself).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The project's packages, lowest layer first: each may import only those before it.
LAYERS = ("sim", "worker", "service", "clients", "benchmarks")

#: Circles that exist today and that issue 28 point 1 (records: TokenRecord's module) and point 3
#: (kinds: a figure registry) remove; the lead empties this list once their branches are merged.
#: Each entry names modules or packages (a package: every module in it); a circle found is known
#: when every module of it lies in one entry.
KNOWN_CIRCLES: list[frozenset[str]] = []

Graph = dict[str, set[str]]


def module_name(path: Path) -> str:
    """``worker/plots/common.py`` → ``worker.plots.common``; a package's ``__init__`` (its
    ``.py`` or ``.pyi``) → the package."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def source_files() -> Iterator[Path]:
    """Every ``.py`` and ``.pyi`` file of the project's packages."""
    for package in LAYERS:
        for suffix in ("py", "pyi"):
            yield from sorted((ROOT / package).rglob(f"*.{suffix}"))


def is_package(path: Path) -> bool:
    return path.stem == "__init__"


def imported(tree: ast.AST, module: str, package: bool, modules: set[str]) -> set[str]:
    """The project modules that the module ``module`` (``package``: an ``__init__``) imports."""
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = absolute(node, module, package)
            for alias in node.names:
                candidate = f"{base}.{alias.name}"
                found.add(candidate if candidate in modules else base)
        elif isinstance(node, ast.Call) and _imports_by_name(node):
            found.add(node.args[0].value)  # type: ignore[attr-defined]
    return {name for name in found if name in modules}


def absolute(node: ast.ImportFrom, module: str, package: bool) -> str:
    """The module a ``from … import`` names, its dots resolved against ``module``'s package."""
    if node.level == 0:
        return node.module or ""
    parts = module.split(".")
    if not package:
        parts.pop()  # a module's package is its parent; a package's is itself
    parts = parts[: len(parts) - (node.level - 1)]
    return ".".join([*parts, *([node.module] if node.module else [])])


def _imports_by_name(node: ast.Call) -> bool:
    """``importlib.import_module("a.b")`` or ``import_module("a.b")`` with a literal name."""
    function = node.func
    name = function.attr if isinstance(function, ast.Attribute) else getattr(function, "id", "")
    return (
        name == "import_module"
        and len(node.args) >= 1
        and isinstance(node.args[0], ast.Constant)
        and isinstance(node.args[0].value, str)
    )


def import_graph() -> Graph:
    """Module → the project modules it imports."""
    files = list(source_files())
    modules = {module_name(path) for path in files}
    graph: Graph = {name: set() for name in modules}
    for path in files:
        name = module_name(path)
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        graph[name] |= imported(tree, name, is_package(path), modules)
    return graph


def circles(graph: Graph) -> list[frozenset[str]]:
    """The strongly connected components of more than one module, and modules that import
    themselves (Tarjan's algorithm, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[frozenset[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, targets = work[-1]
            target = next(targets, None)
            if target is not None:
                if target not in index:
                    index[target] = low[target] = len(index)
                    stack.append(target)
                    on_stack.add(target)
                    work.append((target, iter(sorted(graph[target]))))
                elif target in on_stack:
                    low[node] = min(low[node], index[target])
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = set()
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.add(member)
                    if member == node:
                        break
                if len(component) > 1 or node in graph[node]:
                    found.append(frozenset(component))
    return found


def a_cycle(graph: Graph, component: frozenset[str]) -> list[str]:
    """One shortest import cycle through the component's first module (for the message)."""
    start = min(component)
    paths = {start: [start]}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for target in sorted(graph[node] & component):
                if target == start:
                    return [*paths[node], start]
                if target not in paths:
                    paths[target] = [*paths[node], target]
                    following.append(target)
        frontier = following
    return [start]


@pytest.fixture(scope="module")
def graph() -> Graph:
    return import_graph()


def test_the_graph_sees_every_kind_of_import(graph: Graph) -> None:
    """Imports under TYPE_CHECKING, inside functions and by a literal name all count; a name
    imported from a package is the package, a submodule imported from it the submodule."""
    modules = {"a", "a.b", "a.c", "a.d", "a.e", "a.f"}
    tree = ast.parse(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from a.b import Thing\n"
        "def f():\n    import a.c\n    from a import d\n"
        "class K:\n    def g(self):\n        importlib.import_module('a.e')\n"
        "import numpy\n"
    )
    assert imported(tree, "a.f", False, modules) == {"a.b", "a.c", "a.d", "a.e"}
    assert {"sim", "worker", "service", "clients"} <= set(graph)
    assert sum(map(len, graph.values())) > 100  # the project's own imports were read


def test_relative_imports_resolve() -> None:
    modules = {"a", "a.b", "a.b.c", "a.b.d", "a.e"}
    tree = ast.parse("from . import d\nfrom .. import e\nfrom .d import x\nfrom ..e import y")
    assert imported(tree, "a.b.c", False, modules) == {"a.b.d", "a.e"}
    in_init = ast.parse("from . import c\nfrom .d import x\nfrom .. import e")
    assert imported(in_init, "a.b", True, modules) == {"a.b.c", "a.b.d", "a.e"}
    dotted = ast.parse("import a.b.c\nimportlib.import_module('a.e')\n")
    assert imported(dotted, "a.b.d", False, modules) == {"a.b.c", "a.e"}


def test_circles_are_found() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a", "d"}, "e": {"d"}}
    assert sorted(map(sorted, circles(graph))) == [["a", "b", "c"], ["d"]]
    assert a_cycle(graph, frozenset({"a", "b", "c"})) == ["a", "b", "c", "a"]


def known(component: frozenset[str], entry: frozenset[str]) -> bool:
    """Whether every module of ``component`` is one of ``entry``'s modules or packages."""
    return all(
        any(module == name or module.startswith(f"{name}.") for name in entry)
        for module in component
    )


def test_no_import_circle(graph: Graph) -> None:
    found = circles(graph)
    unexpected = [c for c in found if not any(known(c, entry) for entry in KNOWN_CIRCLES)]
    assert not unexpected, "import circles: " + "; ".join(
        " -> ".join(a_cycle(graph, c)) for c in unexpected
    )
    gone = [sorted(e) for e in KNOWN_CIRCLES if not any(known(c, e) for c in found)]
    assert not gone, f"no longer a circle, remove from KNOWN_CIRCLES: {gone}"


@pytest.mark.parametrize("layer", LAYERS[:-1])
def test_a_layer_imports_nothing_above_it(graph: Graph, layer: str) -> None:
    above = LAYERS[LAYERS.index(layer) + 1 :]
    upward = sorted(
        f"{module} imports {target}"
        for module, targets in graph.items()
        if module.split(".")[0] == layer
        for target in targets
        if target.split(".")[0] in above
    )
    assert not upward, upward
