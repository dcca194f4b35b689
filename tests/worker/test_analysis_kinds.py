"""An analysis kind is one module: a made-up kind (tests/worker/extra_kinds/wobble.py), put on
the package's path in a fresh interpreter as if it were ``worker/analyses/wobble.py``, is an
:class:`AnalysisKind`, a request's kind (the service's schema and its OpenAPI enum), a job kind
of the store with its budget, and its result parses as its own model — with no other file
edited. And :mod:`worker.analyses` imports nothing of :mod:`worker.plots` (the figures are
registered by kind there), counting every import: in functions and under ``TYPE_CHECKING``."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import worker.analyses

EXTRA_KINDS = Path(__file__).parent / "extra_kinds"

#: Run in a fresh interpreter with the folder of made-up kinds as argv[1]; prints what it saw.
CODE = """
import json, sys
import worker.analyses
if len(sys.argv) > 1:
    worker.analyses.__path__.append(sys.argv[1])  # as if its modules were in worker/analyses/
from service.schemas.analyses import AnalysisCreate
from service.store import KINDS
from worker.analyses import AnalysisKind, analysis_result, run_analysis
request = {"kind": "wobble", "non_adapting": True, "mode": "online",
           "grid": {"angles": {"min": 60, "max": 80, "count": 3},
                    "stiffness": {"min": 1e4, "max": 4e4, "count": 4}}}
seen = {"kinds": [kind.value for kind in AnalysisKind], "job_kinds": list(KINDS),
        "enum": AnalysisCreate.model_json_schema()["$defs"]["AnalysisKind"]["enum"]}
try:
    spec = AnalysisCreate.model_validate(request).to_spec()
except ValueError as error:
    seen["refused"] = str(error).splitlines()[-2].strip()  # pydantic's message, without the URL
else:
    result = analysis_result(run_analysis(spec, None).model_dump(mode="json"))
    seen |= {"model": f"{type(result).__module__}.{type(result).__name__}",
             "result": result.model_dump(mode="json"),
             "lanes": KINDS["wobble"].budget(spec).lanes}
print(json.dumps(seen))
"""


def seen(*args: str) -> dict[str, object]:
    """What :data:`CODE` saw, run with ``args``."""
    child = subprocess.run(
        [sys.executable, "-c", CODE, *args], capture_output=True, text=True, timeout=300
    )
    assert child.returncode == 0, child.stderr
    answer: dict[str, object] = json.loads(child.stdout.splitlines()[-1])
    return answer


def test_a_kind_is_its_module() -> None:
    kinds = sorted(path.stem for path in Path(worker.analyses.__file__).parent.glob("*.py"))
    real = [kind for kind in kinds if kind not in ("__init__", "kinds", "registry", "spec")]
    alone = seen()
    assert sorted(alone["kinds"]) == real and alone["enum"] == alone["kinds"]
    assert "wobble" not in alone["job_kinds"]
    assert "Input should be 'stability_map'" in str(alone["refused"])  # no such kind

    added = seen(str(EXTRA_KINDS))
    assert added["kinds"] == added["enum"] == [*alone["kinds"], "wobble"]
    assert added["job_kinds"] == [*alone["job_kinds"], "wobble"]
    assert added["model"] == "worker.analyses.wobble.WobbleResult"
    result = added["result"]
    assert isinstance(result, dict) and result["kind"] == "wobble"
    assert result["starts"] == added["lanes"] == 3 * 4  # the request's grid: 3 × 4 starts
    assert result["grid"] == {"angles": [60.0, 70.0, 80.0],
                              "stiffness": [1e4, 2e4, 3e4, 4e4]}  # fmt: skip


def imported_modules(path: Path) -> set[str]:
    """Every module ``path`` imports anywhere (top level, functions, ``TYPE_CHECKING``)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def test_the_analyses_import_nothing_of_the_plots() -> None:
    package = Path(worker.analyses.__file__).parent
    for path in package.glob("*.py"):
        plots = {m for m in imported_modules(path) if m.split(".")[:2] == ["worker", "plots"]}
        assert not plots, (path.name, plots)
    assert imported_modules(Path(worker.__file__).parent / "plots" / "figures.py") >= {
        "worker.analyses.stability_map"
    }  # the other way round, as it should be
