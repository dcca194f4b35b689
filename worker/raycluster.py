"""Ray's start-up, in one place: every process that runs lanes on Ray starts (or joins) it here.

- an already initialised Ray is used as it is, and left running;
- otherwise, with ``RAY_ADDRESS`` set, ``ray.init`` connects to that cluster (``num_cpus`` is
  then ignored);
- otherwise a new local Ray is started (``address="local"``: never a cluster some ``ray start``
  left running on this machine, which a bare ``ray.init()`` would join) with ``num_cpus`` CPUs
  (all when None), without the dashboard and without worker logs.

Ray itself is imported only when these are called, so importing this module is light.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager


def start_ray(num_cpus: int | None = None) -> bool:
    """Make Ray ready in this process as the module docstring says; returns whether this call
    initialised it (the caller then owns it and shuts it down with :func:`stop_ray`)."""
    import ray

    if ray.is_initialized():
        return False
    if os.environ.get("RAY_ADDRESS"):
        ray.init(log_to_driver=False)
    else:
        ray.init(address="local", num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
    return True


def stop_ray() -> None:
    """Shut Ray down in this process (disconnect from a cluster, stop a local one)."""
    import ray

    if ray.is_initialized():
        ray.shutdown()


@contextmanager
def ray_started(num_cpus: int | None = None) -> Iterator[None]:
    """Ray ready for the block (:func:`start_ray`); shut down at its end if the block started
    it."""
    owns = start_ray(num_cpus)
    try:
        yield
    finally:
        if owns:
            stop_ray()
