"""The compiled kernel is saved to disk once and loaded by later processes (sim.jit), also when
the package is installed read-only and run by another user, as in the Docker image.

A read-only install is emulated with a copy of sim/ in a directory that its process may not
write: the child runs as root without the capabilities that let root ignore file permissions
(``setpriv --bounding-set -dac_override,-dac_read_search``), on directories of mode 0555 (the
virtualenv's interpreter lives under /root, so switching to another user is not an option
here)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest

import sim

SIM = Path(sim.__file__).parent

CHILD = """
import json, sim
from sim import jit, kernel
grid = sim.Grid(sim.Axis(60, 75, 3), sim.Axis(20_000, 30_000, 3))
ev = sim.evaluate(None, "online", grid=grid)
stats = kernel.run_parallel.stats
print(json.dumps({"cache_dir": str(jit.CACHE_DIR), "survivors": int(ev.success.sum()),
                  "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values())}))
"""


UNPRIVILEGED = ["setpriv", "--bounding-set", "-dac_override,-dac_read_search", "--"]


def _run(
    env: dict[str, str], prefix: list[str] | None = None, code: str = CHILD
) -> dict[str, object]:
    child = subprocess.run(
        [*(prefix or []), sys.executable, "-c", code], env=env, capture_output=True, text=True,
        timeout=600, check=False, cwd="/",
    )  # fmt: skip
    assert child.returncode == 0, child.stderr[-2000:]
    return json.loads(child.stdout.strip().splitlines()[-1])


@pytest.fixture
def read_only_install() -> Iterator[tuple[Path, Path, Path]]:
    """(a read-only copy of sim/'s parent, a read-only home, an empty writable TMPDIR)."""
    base = Path(tempfile.mkdtemp(prefix="slipevo-ro-"))
    install, home, scratch = base / "site", base / "home", base / "tmp"
    shutil.copytree(SIM, install / "sim", ignore=shutil.ignore_patterns("__pycache__"))
    home.mkdir()
    scratch.mkdir()
    for directory in (install / "sim", install, home):
        directory.chmod(0o555)
    try:
        yield install, home, scratch
    finally:
        for directory in (install / "sim", install, home):
            directory.chmod(0o755)
        shutil.rmtree(base, ignore_errors=True)


@pytest.mark.skipif(
    os.geteuid() != 0 or not shutil.which("setpriv"), reason="needs root and setpriv"
)
def test_a_read_only_install_caches_in_a_writable_place_and_loads_it_later(
    read_only_install: tuple[Path, Path, Path],
) -> None:
    """Neither the package nor the home directory is writable: the kernel is cached under
    TMPDIR, and the second process loads it instead of compiling."""
    install, home, scratch = read_only_install
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env |= {"PYTHONPATH": str(install), "HOME": str(home), "TMPDIR": str(scratch)}
    first = _run(env, UNPRIVILEGED)
    second = _run(env, UNPRIVILEGED)
    assert first["cache_dir"] == second["cache_dir"] == str(scratch / "slipevo-numba-0")
    assert first["misses"] and not first["hits"]  # compiled, and saved ...
    assert second["hits"] and not second["misses"]  # ... then loaded
    assert first["survivors"] == second["survivors"] > 0
    assert not (install / "sim" / "__pycache__").exists()


def test_numba_cache_dir_is_honoured(tmp_path: Path) -> None:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    code = "import json\nfrom sim import jit\nprint(json.dumps({'cache_dir': str(jit.CACHE_DIR)}))"
    assert _run(env, code=code)["cache_dir"] == str(tmp_path / "slipevo")
