"""A RayEvaluator that starts its own 1-CPU Ray gives the local results, and stops its Ray."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from subprocesses import free_port

from worker.evaluators import CachingEvaluator, LocalEvaluator, RayEvaluator
from worker.ga import evolve
from worker.settings import EvolutionSettings

ray = pytest.importorskip("ray")

SettingsFactory = Callable[..., EvolutionSettings]


def test_own_one_cpu_cluster_gives_local_results(
    small_settings: SettingsFactory, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    if ray.is_initialized():
        ray.shutdown()
    settings = small_settings()
    local = evolve(settings, CachingEvaluator(LocalEvaluator(settings.problem(), settings.grid)))
    with RayEvaluator(settings.problem(), settings.grid, num_cpus=1) as evaluator:
        assert ray.is_initialized()
        assert evaluator.cluster_cpus() == 1
        remote = evolve(settings, CachingEvaluator(evaluator))
        assert len(evaluator.last_node_ids) == evaluator.chunks_per_task  # chunks on 1 CPU
    assert not ray.is_initialized()
    assert remote.to_json() == local.to_json()


def test_without_ray_address_a_running_ray_start_cluster_is_not_joined(
    monkeypatch: pytest.MonkeyPatch, small_settings: SettingsFactory
) -> None:
    """A bare ``ray.init()`` joins the latest ``ray start`` cluster on the machine; the evaluator
    must start its own local one unless RAY_ADDRESS says otherwise. The 1-CPU ``ray start``
    node runs in the foreground in its own process group, so stopping it touches no other Ray
    on the machine."""
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    if ray.is_initialized():
        ray.shutdown()
    ray_cli = str(Path(sys.executable).with_name("ray"))
    address = f"127.0.0.1:{free_port()}"
    node = subprocess.Popen(
        [ray_cli, "start", "--head", "--block", "--node-ip-address=127.0.0.1",
         f"--port={address.rsplit(':', 1)[1]}", "--num-cpus=1", "--include-dashboard=false"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        env={**os.environ, "RAY_USAGE_STATS_ENABLED": "0"},
    )  # fmt: skip
    try:
        _wait_until_up(ray_cli, address)
        settings = small_settings()
        with RayEvaluator(settings.problem(), settings.grid, num_cpus=2) as evaluator:
            assert evaluator.cluster_cpus() == 2  # its own cluster, not the 1-CPU one
    finally:
        node.send_signal(signal.SIGTERM)
        with contextlib.suppress(subprocess.TimeoutExpired):
            node.wait(30)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(node.pid, signal.SIGKILL)
        node.wait()


def _wait_until_up(ray_cli: str, address: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status = [ray_cli, "status", f"--address={address}"]
        if subprocess.run(status, capture_output=True, timeout=30).returncode == 0:
            return
        time.sleep(0.5)
    raise TimeoutError(f"ray start --head at {address} did not come up in {timeout} s")
