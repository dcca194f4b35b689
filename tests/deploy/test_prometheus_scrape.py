"""A real Prometheus (Debian's ``prometheus``, where it is installed) scrapes a real ``slipevo
serve`` with deploy/prometheus.yml — the compose profile's configuration, only its target
(127.0.0.1 and a free port instead of ``api:8000``) and its token file's path changed, plus a
second job with a wrong token — everything on loopback: the target with the token is up and its
figures are queryable; the one with the wrong token is down, refused with a 401."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from typing import Any

import httpx
import pytest
import yaml
from subprocesses import Processes, free_port, upgraded, wait_for

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
TOKEN = "prometheus-scrape-token"
JOB = {
    "mode": "online",
    "criterion": "success_rate",
    "generations": 2,
    "population": 4,
    "seed": 3,
    "grid": {
        "angles": {"min": 60, "max": 80, "count": 3},
        "stiffness": {"min": 10_000, "max": 40_000, "count": 3},
    },
    "scenario": {"t_max": 5},
}


def configuration(folder: Path, api: str) -> Path:
    """deploy/prometheus.yml scraping ``api`` (host:port) every second, its token in a file of
    ``folder``; and a job ``wrong`` that scrapes it with another token."""
    config: dict[str, Any] = yaml.safe_load((ROOT / "deploy" / "prometheus.yml").read_text())
    config["global"].update(scrape_interval="1s", scrape_timeout="1s", evaluation_interval="1s")
    (scrape,) = config["scrape_configs"]
    token = folder / "api-token"
    token.write_text(TOKEN)
    wrong = folder / "wrong-token"
    wrong.write_text("not-the-token")
    scrape["authorization"]["credentials_file"] = str(token)
    scrape["static_configs"] = [{"targets": [api]}]
    other = {**scrape, "job_name": "wrong"}
    other["authorization"] = {**scrape["authorization"], "credentials_file": str(wrong)}
    config["scrape_configs"].append(other)
    path = folder / "prometheus.yml"
    path.write_text(yaml.safe_dump(config))
    return path


def targets(prometheus: str) -> dict[str, dict[str, Any]]:
    """Prometheus's active targets by job, once each has been scraped."""
    try:
        answer = httpx.get(f"{prometheus}/api/v1/targets", timeout=2).json()
    except (httpx.TransportError, ValueError):
        return {}
    found = {t["labels"]["job"]: t for t in answer["data"]["activeTargets"]}
    return found if all(t["health"] != "unknown" for t in found.values()) else {}


def query(prometheus: str, expression: str) -> list[dict[str, Any]]:
    answer = httpx.get(f"{prometheus}/api/v1/query", params={"query": expression}, timeout=5)
    assert answer.status_code == 200, answer.text
    result: list[dict[str, Any]] = answer.json()["data"]["result"]
    return result


def test_prometheus_scrapes_the_api_with_the_token(tmp_path: Path) -> None:
    binary = shutil.which("prometheus")
    if binary is None:
        pytest.skip("Prometheus (Debian's prometheus) is not installed")
    url = upgraded(f"sqlite:///{tmp_path / 'slipevo.db'}")
    processes = Processes(tmp_path, env={"SLIPEVO_API_TOKEN": TOKEN})
    port, web = free_port(), free_port()
    api = f"http://127.0.0.1:{port}"
    prometheus = f"http://127.0.0.1:{web}"
    scraper: subprocess.Popen[bytes] | None = None
    log = tmp_path / "prometheus.log"
    try:
        server = processes.start("serve", "--no-worker", "--port", str(port), "--database-url", url)
        wait_for(lambda: _healthy(api), 60, lambda: processes.log(server))
        headers = {"Authorization": f"Bearer {TOKEN}"}
        assert httpx.post(f"{api}/v1/jobs", json=JOB, headers=headers).status_code == 201
        command = [
            binary,
            f"--config.file={configuration(tmp_path, f'127.0.0.1:{port}')}",
            f"--storage.tsdb.path={tmp_path / 'data'}",
            f"--web.listen-address=127.0.0.1:{web}",
        ]
        with log.open("wb") as out:
            scraper = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT)
        found = wait_for(lambda: targets(prometheus), 60, log.read_text)
        assert found["slipevo"]["health"] == "up", found["slipevo"]
        assert found["wrong"]["health"] == "down" and "401" in found["wrong"]["lastError"]
        (queued,) = query(
            prometheus, 'slipevo_jobs{job="slipevo",status="queued",kind="evolution"}'
        )
        assert queued["value"][1] == "1"
        (alive,) = query(prometheus, 'slipevo_workers_alive{job="slipevo"}')
        assert alive["value"][1] == "0"
        latency = 'slipevo_http_request_duration_seconds_count{route="/v1/jobs",method="POST"}'
        assert [r["metric"]["status"] for r in query(prometheus, latency)] == ["201"]
    finally:
        if scraper is not None:
            scraper.terminate()
            scraper.wait(30)
        processes.stop_all()


def _healthy(base: str) -> bool:
    try:
        return httpx.get(f"{base}/healthz", timeout=2).status_code == 200
    except httpx.TransportError:
        return False
