"""A job worker lowers its CPU priority (SLIPEVO_WORKER_NICE), threads it starts included."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from pydantic import ValidationError

from service.settings import ServiceSettings

#: In a fresh interpreter: lower the priority to 7, then report the main thread's and a new
#: thread's nice values (Linux keeps one per thread; a new thread inherits its creator's).
PROBE = """
import os, threading
from service.cli.jobworker import lower_priority
lower_priority(7)
seen = []
thread = threading.Thread(target=lambda: seen.append(os.getpriority(os.PRIO_PROCESS, 0)))
thread.start(); thread.join()
lower_priority(3)  # never raises it back
print(os.getpriority(os.PRIO_PROCESS, 0), seen[0])
"""


def test_a_worker_lowers_its_priority_and_its_threads_inherit_it() -> None:
    if os.getpriority(os.PRIO_PROCESS, 0) > 3:
        pytest.skip("this process already runs above nice 3")
    done = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["7", "7"]


def test_the_default_is_nice_19_and_bounds_are_those_of_nice(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert ServiceSettings().worker_nice == 19
    monkeypatch.setenv("SLIPEVO_WORKER_NICE", "20")
    with pytest.raises(ValidationError, match="worker_nice"):
        ServiceSettings()
