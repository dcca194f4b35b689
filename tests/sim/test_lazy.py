"""One lazy-import helper (:mod:`sim.lazy`): a package's names are its ``TYPE_CHECKING``
re-exports (``name as name``), each the object of its module once used and none imported
before; a module's deferred names (the client's) resolve to their classes."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import sim
import sim.evaluation
import sim.genome
import sim.params
import worker.analyses
import worker.plots
from sim.lazy import Deferred, deferred_names


def test_a_package_names_its_modules_objects() -> None:
    assert sim.evaluate is sim.evaluation.evaluate and sim.Grid is sim.params.Grid
    assert sim.genome is sys.modules["sim.genome"]  # a submodule, ``from sim import genome``
    assert {"evaluate", "Grid", "genome", "trace"} <= set(dir(sim))
    assert worker.plots.analysis_figure is sys.modules["worker.plots.figures"].analysis_figure
    assert worker.analyses.AnalysisKind is sys.modules["worker.analyses.kinds"].AnalysisKind


@pytest.mark.parametrize(
    ("package", "name"),
    [(sim, "nonesuch"), (worker.plots, "RecoveryUnit"), (worker.plots, "GroupRuns")],
)
def test_a_name_imported_only_for_the_type_checker_is_no_attribute(
    package: object, name: str
) -> None:
    """``worker.plots`` imports ``GroupRuns`` for its annotations (not ``as GroupRuns``)."""
    with pytest.raises(AttributeError, match=f"has no attribute '{name}'"):
        getattr(package, name)


def test_importing_a_package_imports_none_of_its_modules() -> None:
    """None of its lazily named modules: the plots' one eager import is the formats' enum,
    a module that imports nothing (so that the drawing modules need not import the package)."""
    code = (
        "import json, sys, sim, worker.analyses, worker.plots\n"
        "print(json.dumps(sorted(m for m in sys.modules if m.startswith(('sim', 'worker')))))"
    )
    child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert child.returncode == 0, child.stderr
    assert json.loads(child.stdout) == ["sim", "sim.lazy", "worker", "worker.analyses",
                                        "worker.plots", "worker.plots.formats"]  # fmt: skip


def test_deferred_names_resolve_on_use() -> None:
    import clients.client
    from service.schemas.jobs import JobPublic

    names = deferred_names("clients.client")
    assert {"JobPublic", "BaseModel", "PlotFormat"} <= set(names)
    deferred = names["JobPublic"]
    assert isinstance(deferred, Deferred) and deferred.resolve() is JobPublic
    assert deferred.model_validate_json == JobPublic.model_validate_json
    assert isinstance(clients.client.JobPublic, Deferred)
    assert not isinstance(object(), deferred)
