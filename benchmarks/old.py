"""Side-by-side benchmarks: run a benchmark module against another revision's kernel.

    python -m benchmarks.run --old 0af8cd3       # this kernel and the lockstep one, one run

:func:`tree` extracts ``sim/`` and ``worker/`` of a git revision (``git archive``) into a
temporary directory, once; :func:`run_json` runs a benchmark module of *this* checkout in a
child process whose ``PYTHONPATH`` puts that tree first, so ``import sim`` there is the old
kernel while the benchmark code is the same. Benchmark modules print one JSON document on their
last line when given ``--json``. The figures of both revisions come from one run, under the
same load, so their ratio means more than either figure alone.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
#: The last revision of the lockstep NumPy kernel.
LOCKSTEP = "0af8cd3"


def tree(revision: str) -> Path:
    """A directory with ``sim/`` and ``worker/`` of ``revision`` (extracted once)."""
    target = Path(tempfile.gettempdir()) / f"slipevo-{revision}"
    if not (target / "sim" / "__init__.py").exists():
        target.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(
            ["git", "-C", str(ROOT), "archive", revision, "sim", "worker"],
            capture_output=True, check=True,
        ).stdout  # fmt: skip
        subprocess.run(["tar", "-x", "-C", str(target)], input=archive, check=True)
    return target


def run_json(module: str, args: list[str], revision: str | None = None) -> Any:
    """Run ``python -m module --json args`` (with ``revision``'s kernel when given) and return
    the JSON document it prints last.

    ``python -m`` puts its working directory first on the path, so the child runs in the
    revision's tree (or in this checkout) and finds the benchmarks through ``PYTHONPATH``."""
    where = tree(revision) if revision else ROOT
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(dict.fromkeys([str(where), str(ROOT)]))}
    child = subprocess.run(
        [sys.executable, "-m", module, "--json", *args],
        env=env, cwd=where, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(child.stdout.strip().splitlines()[-1])


def ratio(old: float, new: float) -> str:
    """``old / new`` as 'N.N×' (how many times faster the new one is)."""
    return f"{old / new:.1f}×" if new > 0 else "—"
