"""The service commands of ``slipevo`` end to end, against a real server and job worker."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
from live_service import TINY_JOB, TINY_OPTIONS, free_port

pytestmark = pytest.mark.slow


def slipevo(
    *args: str, url: str | None = None, timeout: float = 120
) -> subprocess.CompletedProcess:
    """Run ``slipevo ARGS`` (``SLIPEVO_URL=url``) and capture its output."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("SLIPEVO_")}
    if url is not None:
        env["SLIPEVO_URL"] = url
    return subprocess.run(
        [sys.executable, "-m", "clients.cli", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
    )


def one_error_line(result: subprocess.CompletedProcess) -> str:
    """The single ``error: ...`` line of a failed command (and no traceback)."""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    return lines[0]


@pytest.fixture(scope="module")
def job_id(service_url: str) -> str:
    """A tiny job submitted with ``slipevo submit --wait`` (it succeeded)."""
    result = slipevo(
        "submit", *TINY_OPTIONS, "--name", "cli", "--wait", "--poll", "0.1", url=service_url
    )
    assert result.returncode == 0, result.stderr
    first, *rest = result.stdout.splitlines()
    assert f"job {first} succeeded after 2 generations" in rest
    assert "generation 2/2" in result.stderr and "best " in result.stderr
    return first


def test_submit_wait_ran_the_job(service_url: str, job_id: str) -> None:
    job = httpx.get(f"{service_url}/v1/jobs/{job_id}").json()
    assert job["status"] == "succeeded" and job["name"] == "cli"
    settings = job["settings"]
    assert settings["population"] == TINY_JOB["population"] and settings["seed"] == 3
    assert settings["grid"]["angles"] == {"min": 60.0, "max": 80.0, "count": 4}
    assert settings["scenario"]["t_max"] == 10


def test_status(service_url: str, job_id: str) -> None:
    result = slipevo("status", job_id, "--url", service_url)
    assert result.returncode == 0, result.stderr
    assert f"job {job_id} (cli)" in result.stdout
    assert "succeeded" in result.stdout and "generation 2/2" in result.stdout
    as_json = json.loads(slipevo("status", job_id, "--json", url=service_url).stdout)
    assert as_json == httpx.get(f"{service_url}/v1/jobs/{job_id}").json()


def test_watch_a_finished_job(service_url: str, job_id: str) -> None:
    result = slipevo("watch", job_id, url=service_url)
    assert result.returncode == 0, result.stderr
    assert f"job {job_id} succeeded" in result.stdout


def test_jobs_table(service_url: str, job_id: str) -> None:
    result = slipevo("jobs", "--status", "succeeded", url=service_url)
    assert result.returncode == 0, result.stderr
    assert job_id in result.stdout and "2/2" in result.stdout and "online" in result.stdout
    assert job_id not in slipevo("jobs", "--mode", "offline", url=service_url).stdout


@pytest.mark.parametrize("fmt", ["json", "csv"])
def test_best_to_a_file(service_url: str, job_id: str, tmp_path: Path, fmt: str) -> None:
    out = tmp_path / f"best.{fmt}"
    result = slipevo("best", job_id, "-o", str(out), "--format", fmt, url=service_url)
    assert result.returncode == 0, result.stderr
    expected = httpx.get(f"{service_url}/v1/jobs/{job_id}/best", params={"format": fmt})
    if fmt == "json":
        assert json.loads(out.read_text()) == expected.json()
    else:
        assert out.read_text() == expected.text
    printed = slipevo("best", job_id, "--format", fmt, url=service_url).stdout
    assert printed == out.read_text()


def test_genomes_table(service_url: str, job_id: str) -> None:
    result = slipevo("genomes", "--mode", "online", "--top", "2", url=service_url)
    assert result.returncode == 0, result.stderr
    assert "best 2 rule sets" in result.stdout or "best 1 rule sets" in result.stdout


def test_cancel(service_url: str, job_id: str) -> None:
    submitted = slipevo("submit", *TINY_OPTIONS, "--generations", "300", url=service_url)
    long_id = submitted.stdout.strip()
    result = slipevo("cancel", long_id, url=service_url)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"job {long_id} ")
    watched = slipevo("watch", long_id, "--poll", "0.1", url=service_url)
    assert watched.returncode == 1 and "Traceback" not in watched.stderr
    assert watched.stderr.splitlines()[-1] == f"error: job {long_id} cancelled"
    again = slipevo("cancel", long_id, url=service_url)
    assert again.returncode == 1
    assert "409" in one_error_line(again)


def test_submit_takes_the_model_settings(service_url: str, tmp_path: Path) -> None:
    """``--settings FILE``, ``--adapt`` and the body and rules options reach the job's settings;
    the options given (here also ``--t-max``) override the file."""
    path = tmp_path / "settings.json"
    given = {"adapt": "stiffness", "body": {"mass": 60}, "rules": {"gain_angle": 80},
             "scenario": {"t_max": 4}}  # fmt: skip
    path.write_text(json.dumps(given))
    args = ["submit", *TINY_OPTIONS, "--generations", "1", "--settings", str(path),
            "--adapt", "angle", "--threshold", "0.02", "--idempotency-key", "model-1"]  # fmt: skip
    result = slipevo(*args, url=service_url)
    assert result.returncode == 0, result.stderr
    job_id = result.stdout.strip()
    settings = httpx.get(f"{service_url}/v1/jobs/{job_id}").json()["settings"]
    assert settings["adapt"] == "angle" and settings["scenario"]["t_max"] == 10
    assert settings["body"]["mass"] == 60 and settings["body"]["leg_length"] == 1
    assert (settings["rules"]["gain_angle"], settings["rules"]["threshold"]) == (80, 0.02)
    assert slipevo(*args, url=service_url).stdout.strip() == job_id  # the same request


def test_submit_takes_a_terrain_set(service_url: str) -> None:
    result = slipevo(
        "submit", *TINY_OPTIONS, "--step-heights=-0.5,0", "--aggregate", "min", url=service_url
    )
    assert result.returncode == 0, result.stderr
    job = httpx.get(f"{service_url}/v1/jobs/{result.stdout.strip()}").json()
    assert job["settings"]["scenario"]["step_heights"] == [-0.5, 0.0]
    assert job["settings"]["aggregate"] == "min"
    assert "step_height" in job["settings"]["scenario"]  # the settings' own default, 0


def test_unknown_id_is_one_line_exit_1(service_url: str) -> None:
    for command in ("status", "watch", "best", "cancel"):
        result = slipevo(command, "nope", url=service_url)
        assert result.returncode == 1, command
        assert one_error_line(result) == "error: 404: no job has the id nope"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["submit", "--mode", "sideways"], "'--mode'"),
        (["submit", "--mode", "online", "--population", "2"], "'--population'"),
        (["submit", "--mode", "online", "--angles", "1:2"], "'--angles'"),
        (["submit", "--mode", "online", "--t-max", "5000"], "scenario.t_max"),
        (["submit", "--mode", "online", "--gain-angle", "5000"], "rules.gain_angle"),
        (["submit", "--mode", "online", "--mass", "0"], "'--mass'"),
        (
            ["submit", "--mode", "online", "--step-height", "0", "--step-heights", "0,-1"],
            "'--step-height', '--step-heights'",
        ),
        (["submit", "--mode", "online", "--aggregate", "max"], "'--aggregate'"),
        (["best", "x", "--format", "xml"], "'--format'"),
        (["genomes", "--top", "0"], "'--top'"),
        (["status"], "ID"),
    ],
)
def test_bad_arguments_exit_2_with_one_line(
    service_url: str, args: list[str], message: str
) -> None:
    result = slipevo(*args, url=service_url)
    assert result.returncode == 2, result.stderr
    assert message in one_error_line(result)


def test_a_server_that_is_down_is_one_line_exit_1() -> None:
    url = f"http://127.0.0.1:{free_port()}"
    for args in (["status", "x"], ["jobs"], ["submit", *TINY_OPTIONS]):
        result = slipevo(*args, "--url", url)
        assert result.returncode == 1
        line = one_error_line(result)
        assert line.startswith(f"error: cannot reach the slipevo service at {url}"), line


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def test_analyze_a_jobs_best_on_the_service_and_plot_it(
    service_url: str, job_id: str, tmp_path: Path
) -> None:
    out, figure = tmp_path / "ablation.json", tmp_path / "ablation.png"
    result = slipevo("analyze", "ablation", "--job", job_id, "--wait", "-o", str(out),
                     "--plot", str(figure), url=service_url)  # fmt: skip
    assert result.returncode == 0, result.stderr
    analysis_id = result.stderr.splitlines()[0]
    ablation = json.loads(out.read_text())
    best = httpx.get(f"{service_url}/v1/jobs/{job_id}/best").json()
    both = ablation["variants"][0]
    assert both["adapt"] == "both" and both["success_rate"] == best["success_rate"]
    assert _png_size(figure) == (900, 600)
    served = tmp_path / "served.png"
    result = slipevo("plot", "analysis", analysis_id, "-o", str(served), url=service_url)
    assert result.returncode == 0, result.stderr
    assert _png_size(served) == (900, 600)


def test_plot_a_jobs_figures(service_url: str, job_id: str, tmp_path: Path) -> None:
    fitness, best_map = tmp_path / "fitness.png", tmp_path / "map.svg"
    assert slipevo("plot", "job", job_id, "fitness", "-o", str(fitness), url=service_url)\
        .returncode == 0  # fmt: skip
    assert _png_size(fitness) == (900, 600)
    result = slipevo("plot", "job", job_id, "stability_map", "-o", str(best_map), url=service_url)
    assert result.returncode == 0 and best_map.read_text().lstrip().startswith("<?xml")
    missing = slipevo("plot", "job", "nope", "fitness", "-o", str(fitness), url=service_url)
    assert missing.returncode == 1 and "nope" in one_error_line(missing)
