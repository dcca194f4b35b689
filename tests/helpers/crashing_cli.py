"""``python -m crashing_cli worker ...``: the ``slipevo`` CLI in which every evolution ends its
process hard (``os._exit``, as the OOM killer or a segfault would) when its first generation
starts — a poison job, for the tests of the poison bound (``SLIPEVO_MAX_WORKER_DEATHS``) only.

Nothing in slipevo knows of it: it replaces :func:`worker.ga.step` in this process before the
CLI runs, so the job worker claims the job as usual and dies inside the run.
"""

from __future__ import annotations

import os
from typing import NoReturn

import worker.ga

#: The exit status of a process this hook ended.
EXIT_STATUS = 70


def _die(*args: object, **kwargs: object) -> NoReturn:
    os._exit(EXIT_STATUS)


if __name__ == "__main__":
    worker.ga.step = _die
    from clients.cli.main import app

    app(prog_name="slipevo")
