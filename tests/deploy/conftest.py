"""Fixtures of the deploy tests: Docker, and the images they build (see ``deploy_helpers``).

Each fixture skips with the reason when the machine lacks what it needs (no Docker engine, no
root, no debootstrap, not a Debian host); `.ci/run` installs and starts all of it.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from deploy_helpers import (
    base_image_missing,
    debian_image,
    docker_missing,
    host_debian,
    python_image,
    slipevo_image,
)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Every deploy test in one test process (``--dist loadgroup``), one after another: they
    share the images this conftest builds, and Docker and ``ip netns`` names."""
    here = Path(__file__).parent
    for item in items:
        if item.path.is_relative_to(here):
            item.add_marker(pytest.mark.xdist_group("deploy"))


@pytest.fixture(scope="session")
def docker() -> None:
    """A Docker engine that answers."""
    if reason := docker_missing():
        pytest.skip(reason)


@pytest.fixture(scope="session")
def debian(docker: None) -> str:
    """The tag of a minimal Debian image of the host's release (debootstrap, docker import)."""
    if reason := base_image_missing():
        pytest.skip(reason)
    release = host_debian()
    assert release is not None
    return debian_image(release)


@pytest.fixture(scope="session")
def python_base(debian: str) -> str:
    """The tag of the stand-in for the official Python image (python3 from apt)."""
    return python_image(debian)


@pytest.fixture(scope="session")
def image(python_base: str) -> str:
    """The tag of slipevo's image, built from the Dockerfile on ``python_base``."""
    return slipevo_image(python_base)
