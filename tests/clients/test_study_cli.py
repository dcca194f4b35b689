"""``slipevo study …`` end to end, against a real server and job worker; and its command line
(every job option of ``slipevo submit``, bad ``--vary`` input) without one."""

from __future__ import annotations

import dataclasses
import itertools
import json
import re
import subprocess
from pathlib import Path
from typing import Any

import httpx
import pytest
import typer
from rich.console import Console
from small import TINY_GRID
from test_cli_service import one_error_line, slipevo

import sim
from clients.cli.main import app
from clients.cli.study.summary import best_line, summary_table
from service.records import BestSoFar, JobStatus
from service.summaries import StudyRun, summarise
from worker.fitness import Criterion

#: A tiny study's base job: TINY_GRID, t_max 5 s, population 4, 2 generations, online, seed 5.
BASE_OPTIONS = [
    "--mode", "online", "--generations", "2", "--population", "4", "--seed", "5",
    "--angles", f"{TINY_GRID.angles.min:g}:{TINY_GRID.angles.max:g}:{TINY_GRID.angles.count}",
    "--stiffness",
    f"{TINY_GRID.stiffness.min:g}:{TINY_GRID.stiffness.max:g}:{TINY_GRID.stiffness.count}",
    "--t-max", "5",
]  # fmt: skip
#: The options of ``study submit`` that differ from ``submit``'s of the same name, and its own.
STUDY_OWN = {"name", "mode", "priority", "idempotency_key", "wait", "poll"}
STUDY_ADDED = ["vary", "vary_file", "replicates", "replicate_over"]


def _text(value: Any) -> Any:
    """A JSON form of a parameter's attribute (``repr`` without module paths otherwise)."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list | tuple):
        return [_text(v) for v in value]
    return re.sub(r"\b(?:[A-Za-z_]\w*\.)+([A-Za-z_]\w*)", r"\1", repr(value))


def parameters(command: str) -> list[dict[str, Any]]:
    """Every parameter of ``slipevo COMMAND`` (see :func:`parameters_of`)."""
    return parameters_of(typer.main.get_command(app).commands[command])  # type: ignore[attr-defined]


def parameters_of(click_command: Any) -> list[dict[str, Any]]:
    """Every parameter of a click command as click sees it: flags, type, default, bounds, help."""
    found = []
    for p in click_command.params:
        descriptor = getattr(p, "type_descriptor", None)
        info = getattr(descriptor, "parameter_info", None)
        found.append(
            {
                "name": p.name,
                "opts": list(p.opts),
                "secondary_opts": list(p.secondary_opts),
                "kind": type(p).__name__,
                "annotation": _text(getattr(descriptor, "annotation", None)),
                "parser": getattr(getattr(info, "parser", None), "__name__", None),
                "case_sensitive": getattr(info, "case_sensitive", None),
                "dir_okay": getattr(info, "dir_okay", None),
                "exists": getattr(info, "exists", None),
                "min": _text(getattr(p, "min", None)),
                "max": _text(getattr(p, "max", None)),
                "default": _text(p.default),
                "required": p.required,
                "help": getattr(p, "help", None),
                "metavar": p.metavar,
                "show_default": _text(getattr(p, "show_default", None)),
                "rich_help_panel": getattr(p, "rich_help_panel", None),
                "is_flag": getattr(p, "is_flag", None),
                "multiple": p.multiple,
                "nargs": p.nargs,
                "envvar": _text(p.envvar),
            }
        )
    return found


def study_parameters(command: str) -> list[dict[str, Any]]:
    """The click parameters of ``slipevo study COMMAND`` (as :func:`parameters_of` describes
    them)."""
    group = typer.main.get_command(app).commands["study"]  # type: ignore[attr-defined]
    return parameters_of(group.commands[command])


def test_study_submit_takes_every_job_option_of_submit() -> None:
    submit = {p["name"]: p for p in parameters("submit")}
    study = {p["name"]: p for p in study_parameters("submit")}
    assert set(study) == set(submit) | set(STUDY_ADDED)
    for name, parameter in submit.items():
        if name not in STUDY_OWN:
            assert study[name] == parameter, name
    assert study["name"]["required"] and not submit["name"]["required"]
    assert submit["mode"]["required"] and not study["mode"]["required"]
    assert study["vary"]["multiple"] and study["vary"]["metavar"] == "PATH=V1,V2,…"


@pytest.mark.parametrize(
    ("vary", "message"),
    [
        (
            ["body.mass"],
            "error: Invalid value for '--vary': expected PATH=V1,V2,…, got 'body.mass'",
        ),
        (["body.mass=70,,80"], "body.mass: an empty value in '70,,80' (value 2)"),
        (["scenario.step_heights=[0,-0.5"], "unclosed '['"),
        (["body.mass=nan"], "nan is not a finite number"),
        (["seed=1", "seed=2"], "seed is varied twice"),
    ],
)
def test_bad_vary_is_one_line_exit_2(vary: list[str], message: str) -> None:
    """Refused before any request (no server at the default URL is needed)."""
    args = [arg for text in vary for arg in ("--vary", text)]
    result = slipevo("study", "submit", "--name", "bad", *BASE_OPTIONS, *args)
    assert result.returncode == 2, result.stderr
    assert message in one_error_line(result)


@pytest.mark.parametrize(
    ("content", "extra", "message"),
    [
        ("{", [], "is not valid JSON"),
        ("[1, 2]", [], "expected a JSON object of path → values, or a non-empty list of them"),
        ("[]", [], "expected a JSON object"),
        ('{"seed": [1]}', ["--vary", "seed=1"], "give --vary or --vary-file, not both"),
    ],
)
def test_bad_vary_file_is_one_line_exit_2(
    tmp_path: Path, content: str, extra: list[str], message: str
) -> None:
    path = tmp_path / "vary.json"
    path.write_text(content)
    result = slipevo("study", "submit", "--name", "bad", *BASE_OPTIONS, "--vary-file", str(path),
                     *extra)  # fmt: skip
    assert result.returncode == 2, result.stderr
    assert message in one_error_line(result)


def test_mode_is_required_unless_varied() -> None:
    options = [o for o in BASE_OPTIONS if o not in ("--mode", "online")]
    result = slipevo("study", "submit", "--name", "m", *options)
    assert result.returncode == 2
    assert one_error_line(result) == (
        "error: Invalid value for '--mode': give --mode, or vary it (--vary mode=offline,online)"
    )


def rendered(summary: Any) -> list[str]:
    """The lines of the summary table on a 160-column console without colour."""
    console = Console(width=160, color_system=None, record=True)
    console.print(summary_table(summary))
    return console.export_text().splitlines()


def run(index: int, terrain: list[float] | None, seed: int, figures: tuple[float, float] | None
        ) -> StudyRun:  # fmt: skip
    """A run of the robustness study: succeeded with these (success %, recovery s), or still
    running (None)."""
    best = None
    if figures is not None:
        success, recovery = figures
        best = BestSoFar(genome=[0.5] * 10, success_rate=success, mean_recovery=recovery,
                         generation=1)  # fmt: skip
    status = JobStatus.RUNNING if figures is None else JobStatus.SUCCEEDED
    return StudyRun(index, f"job{index}", {"scenario.step_heights": terrain, "seed": seed},
                    status, sim.Mode.ONLINE, Criterion.SUCCESS_RATE, best)  # fmt: skip


def test_summary_table_of_fixed_figures() -> None:
    """Hand-worked: flat 43.75, 50, 56.25 % → 50.00 ± 6.25 (median 50.00); the terrain set's
    two finished runs 55, 61 % → 58.00 ± 4.24, Δ +8.00; its third run still running."""
    terrain = [0.0, -0.5, -1.0, -2.5]
    runs = [
        run(0, None, 5, (50.0, 2.1)), run(1, None, 6, (56.25, 1.9)), run(2, None, 7, (43.75, 2.5)),
        run(3, terrain, 5, (55.0, 2.0)), run(4, terrain, 6, (61.0, 1.8)), run(5, terrain, 7, None),
    ]  # fmt: skip
    summary = summarise("s1", runs, replicate_over="seed")
    lines = rendered(summary)
    assert "study s1: 5/6 runs finished so far (complete: false" in lines[0]
    flat = next(line for line in lines if line.startswith("│ 0: "))
    flat_recovery = lines[lines.index(flat) + 1]
    assert "scenario.step_heights=null (reference)" in flat and "│ 3/3 │" in flat
    assert "50.00 ± 6.25" in flat and "43.75–56.25" in flat and "│ 56.25 │" in flat
    assert "mean recovery (seconds)" in flat_recovery and "2.17 ± 0.31" in flat_recovery
    assert "2.10" in flat_recovery and "1.90–2.50" in flat_recovery
    row = next(line for line in lines if line.startswith("│ 1: "))
    assert "scenario.step_heights=[0.0, -0.5, -1.0, -2.5]" in row and "│ 2/3 │" in row
    assert "58.00 ± 4.24" in row and "55.00–61.00" in row
    versus = summary.groups[1].versus_reference.success_rate  # type: ignore[union-attr]
    assert f"+8.00 [{versus.ci_low:+.2f}, {versus.ci_high:+.2f}]" in row
    assert f"{versus.p_value:.3g}" in row
    assert "Δ: the group's mean − group 0's (the reference)" in " ".join(lines)
    assert best_line(summary) == (
        "best run: job job4 of group 1 (seed 6): success 61.00%, mean recovery 1.80 seconds "
        "(generation 1)"
    )


# -- against a real server and job worker ---------------------------------------------------

#: The study the tests follow: flat ground vs a terrain set (the robustness question), 2 seeds.
TERRAINS = [None, [0.0, -0.5]]
SEEDS = [5, 6]


def api_get(url: str, path: str, **params: Any) -> Any:
    """The JSON of ``GET url/path`` (checked 200)."""
    response = httpx.get(f"{url}{path}", params=params, timeout=30)
    assert response.status_code == 200, response.text
    return response.json()


def study_jobs(url: str, study_id: str) -> list[dict[str, Any]]:
    """The study's jobs as ``GET /v1/jobs?study=ID`` lists them, by variant (the study's
    order: its job list by index)."""
    listed = api_get(url, "/v1/jobs", study=study_id, limit=200)
    assert listed["count"] == len(listed["data"])
    order = [j["job_id"] for j in api_get(url, f"/v1/studies/{study_id}")["jobs"]]
    by_id = {job["id"]: job for job in listed["data"]}
    assert sorted(by_id) == sorted(order)
    return [by_id[job_id] for job_id in order]


@pytest.fixture(scope="module")
def waited(service_url: str) -> tuple[str, subprocess.CompletedProcess[str]]:
    """A tiny study submitted with ``slipevo study submit --wait`` (it succeeded)."""
    result = slipevo(
        "study", "submit", "--name", "robust", *BASE_OPTIONS,
        "--vary", "scenario.step_heights=null,[0,-0.5]", "--replicates", "2",
        "--wait", "--poll", "0.1", url=service_url, timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    return result.stdout.splitlines()[0], result


@pytest.fixture(scope="module")
def study_id(waited: tuple[str, subprocess.CompletedProcess[str]]) -> str:
    return waited[0]


@pytest.mark.slow
def test_submit_makes_a_job_per_variant(service_url: str, study_id: str) -> None:
    """Checked on the API's job list filtered by study: the factorial of --vary (first
    slowest) × the replicate seeds from --seed (fastest), each job the base with its values."""
    jobs = study_jobs(service_url, study_id)
    expected = [
        {"scenario.step_heights": terrain, "seed": seed}
        for terrain, seed in itertools.product(TERRAINS, SEEDS)
    ]
    assert [job["variant"] for job in jobs] == expected
    for job, values in zip(jobs, expected, strict=True):
        settings = job["settings"]
        assert job["study_id"] == study_id and job["status"] == "succeeded"
        assert settings["seed"] == values["seed"]
        assert settings["scenario"].get("step_heights") == values["scenario.step_heights"]
        assert (settings["population"], settings["generations"], settings["mode"]) == (
            4, 2, "online"
        )  # fmt: skip
        assert settings["grid"]["angles"] == dataclasses.asdict(TINY_GRID.angles)
        assert settings["scenario"]["t_max"] == 5


@pytest.mark.slow
def test_submit_wait_follows_to_the_end(
    service_url: str, waited: tuple[str, subprocess.CompletedProcess[str]]
) -> None:
    study_id, result = waited
    assert result.stderr.splitlines()[0] == f"study {study_id} (robust): 4 jobs queued"
    progress = [
        line for line in result.stderr.splitlines()[1:] if line.startswith(f"study {study_id} ")
    ]
    done = [int(re.search(r"generation (\d+)/8", line)[1]) for line in progress]  # type: ignore[index]
    assert done == sorted(done) and done[0] < 8 and done[-1] == 8 and len(done) >= 3
    assert any(re.search(r", ETA \d+ s", line) for line in progress[:-1])  # the service's
    assert progress[-1].startswith(
        f"study {study_id} succeeded: 4/4 jobs finished (4 succeeded), 0 running, generation 8/8"
    )
    assert result.stdout.splitlines()[1] == (
        f"study {study_id} succeeded: 4 jobs, 8 generations (slipevo study summary {study_id})"
    )
    assert api_get(service_url, f"/v1/studies/{study_id}")["status"] == "succeeded"


@pytest.mark.slow
def test_status_and_json(service_url: str, study_id: str) -> None:
    result = slipevo("study", "status", study_id, url=service_url)
    assert result.returncode == 0, result.stderr
    assert f"study {study_id} (robust)" in result.stdout
    assert "succeeded" in result.stdout and "4/4 finished: 4 succeeded" in result.stdout
    for job in study_jobs(service_url, study_id):
        assert job["id"] in result.stdout
    as_json = json.loads(slipevo("study", "status", study_id, "--json", url=service_url).stdout)
    assert as_json == api_get(service_url, f"/v1/studies/{study_id}")


@pytest.mark.slow
def test_watch_a_finished_study(service_url: str, study_id: str) -> None:
    result = slipevo("study", "watch", study_id, url=service_url)
    assert result.returncode == 0, result.stderr
    assert f"study {study_id} succeeded" in result.stdout


@pytest.mark.slow
def test_list(service_url: str, study_id: str) -> None:
    result = slipevo("study", "list", url=service_url)
    assert result.returncode == 0, result.stderr
    assert study_id in result.stdout and "robust" in result.stdout and "4/4" in result.stdout
    assert study_id in slipevo("study", "list", "--status", "succeeded", url=service_url).stdout
    assert study_id not in slipevo("study", "list", "--status", "queued", url=service_url).stdout
    assert study_id in slipevo("study", "list", "--name", "ROBU", url=service_url).stdout
    assert study_id not in slipevo("study", "list", "--name", "other", url=service_url).stdout


@pytest.mark.slow
def test_summary_json_and_csv_are_the_apis(service_url: str, study_id: str) -> None:
    path = f"/v1/studies/{study_id}/summary"
    as_json = slipevo("study", "summary", study_id, "--json", url=service_url)
    assert as_json.returncode == 0, as_json.stderr
    assert json.loads(as_json.stdout) == api_get(service_url, path)
    other = slipevo("study", "summary", study_id, "--json", "--reference", "1", url=service_url)
    assert json.loads(other.stdout) == api_get(service_url, path, reference=1)
    assert json.loads(other.stdout)["reference"] == 1
    as_csv = slipevo("study", "summary", study_id, "--csv", url=service_url)
    expected = httpx.get(f"{service_url}{path}", params={"format": "csv"}).text
    assert as_csv.returncode == 0 and as_csv.stdout == expected


def figure_cells(described: dict[str, Any]) -> list[str]:
    """A figure's cells in the table, from the API's numbers: mean ± sd, median, min–max."""
    return [
        f"{described['mean']:.2f} ± {described['sd']:.2f}",
        f"{described['median']:.2f}",
        f"{described['min']:.2f}–{described['max']:.2f}",
    ]


@pytest.mark.slow
def test_summary_table_shows_the_apis_figures(service_url: str, study_id: str) -> None:
    result = slipevo("study", "summary", study_id, "--reference", "1", url=service_url)
    assert result.returncode == 0, result.stderr
    summary = api_get(service_url, f"/v1/studies/{study_id}/summary", reference=1)
    text = result.stdout
    assert f"study {study_id}: 4/4 runs finished (complete)" in text
    lines = text.splitlines()
    flat, terrain = summary["groups"]
    assert flat["values"] == {"scenario.step_heights": None}
    rows = {
        index: next(line for line in lines if line.startswith(f"│ {index}: ")) for index in (0, 1)
    }
    assert "scenario.step_heights=null" in rows[0] and "(reference)" in rows[1]
    for group in (flat, terrain):
        row = rows[group["index"]]
        following = lines[lines.index(row) + 1]  # the mean recovery row
        assert f"{group['n']}/{group['runs_total']}" in row
        for cell in figure_cells(group["success_rate"]):
            assert cell in row, (cell, row)
        for cell in figure_cells(group["mean_recovery"]):
            assert cell in following, (cell, following)
        assert f"{group['best']['success_rate']:.2f}" in row
    versus = flat["versus_reference"]["success_rate"]
    assert (
        f"{versus['difference']:+.2f} [{versus['ci_low']:+.2f}, {versus['ci_high']:+.2f}]"
        in (rows[0])
    )
    assert f"{versus['p_value']:.3g}" in rows[0]
    best = summary["best"]
    assert f"best run: job {best['job_id']} of group {best['group']}" in text


@pytest.mark.slow
def test_best_writes_the_best_runs_best(service_url: str, study_id: str, tmp_path: Path) -> None:
    """``study best -o`` writes the job best (``slipevo best``'s format) of the study's best
    run: the highest success rate of the jobs' final bests (ties: the lower mean recovery)."""
    out = tmp_path / "best.json"
    result = slipevo("study", "best", study_id, "-o", str(out), url=service_url)
    assert result.returncode == 0, result.stderr
    written = json.loads(out.read_text())
    bests = [job["best"] for job in study_jobs(service_url, study_id)]
    top = max(bests, key=lambda b: (b["success_rate"], -b["mean_recovery"]))
    assert (written["success_rate"], written["mean_recovery"]) == (
        top["success_rate"], top["mean_recovery"]
    )  # fmt: skip
    assert written == api_get(service_url, f"/v1/jobs/{written['job_id']}/best")
    job_best = tmp_path / "job.json"
    slipevo("best", written["job_id"], "-o", str(job_best), url=service_url)
    assert job_best.read_text() == out.read_text()  # byte for byte slipevo best's
    as_csv = slipevo("study", "best", study_id, "--format", "csv", url=service_url)
    expected = httpx.get(f"{service_url}/v1/jobs/{written['job_id']}/best?format=csv").text
    assert as_csv.stdout == expected


@pytest.mark.slow
def test_vary_file(service_url: str, tmp_path: Path) -> None:
    """``--vary-file``: the request's vary as JSON; ``--mode`` left out, as it is varied."""
    path = tmp_path / "vary.json"
    path.write_text(json.dumps({"mode": ["offline", "online"], "body.mass": [70, 90]}))
    options = [o for o in BASE_OPTIONS if o not in ("--mode", "online")]
    result = slipevo("study", "submit", "--name", "file", *options, "--generations", "300",
                     "--vary-file", str(path), url=service_url)  # fmt: skip
    assert result.returncode == 0, result.stderr
    study_id = result.stdout.strip()
    jobs = study_jobs(service_url, study_id)
    expected = [{"mode": m, "body.mass": b} for m, b in itertools.product(["offline", "online"],
                                                                            [70, 90])]  # fmt: skip
    assert [job["variant"] for job in jobs] == expected
    assert [(j["settings"]["mode"], j["settings"]["body"]["mass"]) for j in jobs] == [
        (v["mode"], v["body.mass"]) for v in expected
    ]
    assert slipevo("study", "cancel", study_id, url=service_url).returncode == 0


@pytest.mark.slow
def test_plot_a_studys_figures(service_url: str, study_id: str, tmp_path: Path) -> None:
    curves, boxes = tmp_path / "curves.png", tmp_path / "boxes.svg"
    result = slipevo("plot", "study", study_id, "curves", "-o", str(curves), url=service_url)
    assert result.returncode == 0, result.stderr
    served = httpx.get(f"{service_url}/v1/studies/{study_id}/plots/curves").content
    assert curves.read_bytes() == served and served.startswith(b"\x89PNG\r\n\x1a\n")
    result = slipevo("plot", "study", study_id, "boxes", "-o", str(boxes), url=service_url)
    assert result.returncode == 0, result.stderr
    assert boxes.read_text().lstrip().startswith("<?xml") and "<svg" in boxes.read_text()


@pytest.mark.slow
def test_cancel(service_url: str) -> None:
    submitted = slipevo(
        "study", "submit", "--name", "long", *BASE_OPTIONS, "--generations", "300",
        "--vary", "body.mass=70,90", "--vary", "criterion=success_rate,recovery_time",
        "--idempotency-key", "long-1", url=service_url,
    )  # fmt: skip
    assert submitted.returncode == 0, submitted.stderr
    long_id = submitted.stdout.strip()
    jobs = study_jobs(service_url, long_id)
    assert [job["variant"] for job in jobs] == [
        {"body.mass": mass, "criterion": criterion}
        for mass, criterion in itertools.product([70, 90], ["success_rate", "recovery_time"])
    ]
    assert [job["settings"]["body"]["mass"] for job in jobs] == [70, 70, 90, 90]
    again = slipevo(
        "study", "submit", "--name", "long", *BASE_OPTIONS, "--generations", "300",
        "--vary", "body.mass=70,90", "--vary", "criterion=success_rate,recovery_time",
        "--idempotency-key", "long-1", url=service_url,
    )  # fmt: skip
    assert again.stdout.strip() == long_id  # the same study
    result = slipevo("study", "cancel", long_id, url=service_url)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"study {long_id} ")
    watched = slipevo("study", "watch", long_id, "--poll", "0.1", url=service_url)
    assert watched.returncode == 1 and "Traceback" not in watched.stderr
    assert watched.stderr.splitlines()[-1] == f"error: study {long_id} cancelled (4 cancelled)"
    assert {job["status"] for job in study_jobs(service_url, long_id)} == {"cancelled"}
    summary = slipevo("study", "summary", long_id, url=service_url)
    assert summary.returncode == 0, summary.stderr
    assert "0/4 runs finished" in summary.stdout
    best = slipevo("study", "best", long_id, url=service_url)
    assert best.returncode == 1
    assert one_error_line(best) == f"error: study {long_id} has no finished run yet"


@pytest.mark.slow
@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--vary", "body.weight=70,80"], "body.weight"),
        (["--vary", "seed=1,2", "--replicates", "2"], "replicates"),
        (["--vary", "body.mass=70,-1"], "body.mass"),
    ],
)
def test_vary_the_service_refuses_is_one_line_exit_2(
    service_url: str, args: list[str], message: str
) -> None:
    result = slipevo("study", "submit", "--name", "bad", *BASE_OPTIONS, *args, url=service_url)
    assert result.returncode == 2, result.stderr
    assert message in one_error_line(result)


@pytest.mark.slow
def test_unknown_study_is_one_line_exit_1(service_url: str) -> None:
    for command in ("status", "watch", "summary", "best", "cancel"):
        result = slipevo("study", command, "nope", url=service_url)
        assert result.returncode == 1, command
        assert "nope" in one_error_line(result)
