"""slipevo installs from its locks (``make lock`` writes them): every dependency pyproject.toml
names is pinned there, with hashes, at a version its bounds allow; the runtime lock (the
image's) is the dev lock (make's) without the dev tools; make and the image install from them
with ``--require-hashes``."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[2]
RUNTIME, DEV = ROOT / "requirements-lock.txt", ROOT / "requirements-dev-lock.txt"


def pins(lock: Path) -> dict[str, str]:
    """name → pinned version of every requirement of ``lock``, each checked to carry hashes."""
    entries = re.split(r"\n(?=\S)", lock.read_text())
    out: dict[str, str] = {}
    for entry in entries:
        if entry.startswith("#"):
            continue
        found = re.match(r"([A-Za-z0-9._-]+)==(\S+) \\", entry)
        assert found, entry[:200]
        assert re.search(r"--hash=sha256:[0-9a-f]{64}", entry), f"{found[1]} has no hash"
        out[canonicalize_name(found[1])] = found[2]
    return out


def declared() -> tuple[list[Requirement], list[Requirement]]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    runtime = [Requirement(text) for text in project["dependencies"]]
    return runtime, [Requirement(text) for text in project["optional-dependencies"]["dev"]]


def test_every_declared_dependency_is_pinned_within_its_bounds() -> None:
    runtime, dev = declared()
    for lock, requirements in ((RUNTIME, runtime), (DEV, runtime + dev)):
        pinned = pins(lock)
        for requirement in requirements:
            version = pinned.get(canonicalize_name(requirement.name))
            assert version is not None, (lock.name, requirement.name)
            assert requirement.specifier.contains(version), (lock.name, str(requirement), version)


def test_the_runtime_lock_is_the_dev_lock_without_the_dev_tools() -> None:
    runtime, dev = pins(RUNTIME), pins(DEV)
    assert {name: dev.get(name) for name in runtime} == runtime
    assert not {"pytest", "ruff", "mypy", "playwright", "schemathesis"} & set(runtime)


def test_make_and_the_image_install_from_the_locks() -> None:
    makefile = (ROOT / "Makefile").read_text()
    assert "$(BIN)/pip install --quiet --require-hashes -r $(DEV_LOCK)" in makefile
    assert "$(BIN)/pip install --quiet --no-deps -e ." in makefile
    assert f"DEV_LOCK := {DEV.name}" in makefile and f"LOCK := {RUNTIME.name}" in makefile
    dockerfile = (ROOT / "Dockerfile").read_text()
    assert f"pip install --require-hashes -r /src/{RUNTIME.name}" in dockerfile
    assert "pip install --no-deps /src" in dockerfile
