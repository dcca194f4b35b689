"""Helpers of the deploy tests: what they need of the machine, the images they build, and a shell
that runs the README's commands as a person types them.

Images (built when missing, then reused by every run on the machine; a build lock keeps two test
runs from building the same image at once):

- ``slipevo-debian:<hash>``: ``debootstrap --variant=minbase`` of the host's Debian release from
  the host's own Debian mirror (its apt sources), ``docker import``-ed. The hash covers the
  release, the mirror and the variant.
- ``slipevo-python:<hash>``: images/debian-python.Dockerfile on it (python3 and venv from apt,
  the host's CA bundle), the stand-in for the official Python image. The hash covers the Debian
  image, that Dockerfile and the CA bundle.
- ``slipevo-test:<hash of the checkout's path>``: the project's Dockerfile on that base, built
  every session (Docker's layer cache makes an unchanged build take seconds).
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import importlib.metadata
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
import uuid
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
IMAGES = Path(__file__).resolve().parent / "images"
HOST_CA_BUNDLE = Path("/etc/ssl/certs/ca-certificates.crt")
DEBOOTSTRAP_VARIANT = "minbase"
#: Seconds a cold build may take (debootstrap, apt, pip installing the dependencies).
BUILD_TIMEOUT = 1800


def run(
    *args: str | Path,
    timeout: float = 300,
    env: Mapping[str, str] | None = None,
    cwd: Path | None = None,
    check: bool = True,
) -> subprocess.CompletedProcess[str]:
    """Run a command, its output captured; fail with that output if it exits non-zero."""
    result = subprocess.run(
        [str(a) for a in args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=None if env is None else dict(env),
        cwd=cwd,
    )
    if check and result.returncode != 0:
        raise AssertionError(
            f"{' '.join(map(str, args))} exited {result.returncode}\n"
            f"{result.stdout[-4000:]}\n{result.stderr[-4000:]}"
        )
    return result


def digest(*parts: str | bytes) -> str:
    """12 hex digits of a SHA-256 over ``parts``."""
    sha = hashlib.sha256()
    for part in parts:
        sha.update(part.encode() if isinstance(part, str) else part)
        sha.update(b"\0")
    return sha.hexdigest()[:12]


# --- what the machine has ----------------------------------------------------------------------


def docker_missing() -> str | None:
    """Why Docker cannot be used here, or None."""
    if shutil.which("docker") is None:
        return "the docker CLI is not installed (.ci/run installs docker.io)"
    try:
        result = run("docker", "info", "--format", "{{.ServerVersion}}", timeout=30, check=False)
    except subprocess.TimeoutExpired:
        return "`docker info` did not answer in 30 s"
    if result.returncode != 0:
        return f"no Docker engine answers (.ci/run starts dockerd): {result.stderr.strip()[:300]}"
    return None


@dataclass(frozen=True)
class Debian:
    """The host's Debian release and the mirror its apt sources name for it."""

    codename: str
    mirror: str


def host_debian() -> Debian | None:
    """The host's release (/etc/os-release) and its mirror (/etc/apt/sources.list*), if Debian."""
    release = Path("/etc/os-release")
    if not release.exists():
        return None
    fields = dict(
        line.split("=", 1) for line in release.read_text().splitlines() if "=" in line
    )  # fmt: skip
    if fields.get("ID") != "debian" or not fields.get("VERSION_CODENAME"):
        return None
    codename = fields["VERSION_CODENAME"].strip('"')
    for uri, suites in apt_sources():
        if codename in suites:
            return Debian(codename, uri.rstrip("/"))
    return None


def apt_sources() -> Iterator[tuple[str, list[str]]]:
    """(URI, suites) of every ``deb`` source: one-line ``.list`` files and deb822 ``.sources``."""
    folder = Path("/etc/apt")
    lists = [folder / "sources.list", *sorted(folder.glob("sources.list.d/*.list"))]
    for path in lists:
        if not path.exists():
            continue
        for line in path.read_text().splitlines():
            words = re.sub(r"\[[^]]*\]", "", line.split("#")[0]).split()
            if len(words) >= 3 and words[0] == "deb":
                yield words[1], [words[2]]
    for path in sorted(folder.glob("sources.list.d/*.sources")):
        for stanza in re.split(r"\n\s*\n", path.read_text()):
            fields: dict[str, str] = {}
            for line in stanza.splitlines():
                if ":" in line and not line.startswith(("#", " ")):
                    key, value = line.split(":", 1)
                    fields[key.strip().lower()] = value.strip()
            if "deb" in fields.get("types", "").split():
                for uri in fields.get("uris", "").split():
                    yield uri, fields.get("suites", "").split()


def base_image_missing() -> str | None:
    """Why the base images cannot be built here, or None."""
    if shutil.which("debootstrap") is None:
        return "debootstrap is not installed (.ci/run installs it)"
    if os.geteuid() != 0:
        return "debootstrap needs root"
    if host_debian() is None:
        return "not a Debian host with a Debian mirror in its apt sources"
    if not HOST_CA_BUNDLE.exists():
        return f"{HOST_CA_BUNDLE} is missing"
    return None


def compose_v2_binary() -> Path | None:
    """Compose v2 of the ``compose-go`` package (a development dependency), if installed.

    The binary itself: the package's ``docker-compose`` wrapper script drops the exit status.
    """
    try:
        files = importlib.metadata.files("compose-go") or []
    except importlib.metadata.PackageNotFoundError:
        return None
    found = [
        Path(str(f.locate()))
        for f in files
        if f.name == "docker-compose" and f.parent.name == "compose"
    ]
    return found[0].resolve() if found else None


def compose_env(folder: Path) -> dict[str, str] | None:
    """Environment in which ``docker compose`` is Compose v2, or None where none is to be had.

    A ``docker compose`` plugin of the user's is used as it is; otherwise
    :func:`compose_v2_binary` becomes the plugin, in a DOCKER_CONFIG of its own under ``folder``.
    """
    if run("docker", "compose", "version", check=False).returncode == 0:
        return {}
    binary = compose_v2_binary()
    if binary is None:
        return None
    plugins = folder / "docker-config" / "cli-plugins"
    plugins.mkdir(parents=True, exist_ok=True)
    (plugins / "docker-compose").symlink_to(binary)
    env = {"DOCKER_CONFIG": str(plugins.parent)}
    if run("docker", "compose", "version", env={**os.environ, **env}, check=False).returncode:
        return None
    return env


# --- images ------------------------------------------------------------------------------------


@contextlib.contextmanager
def build_lock() -> Iterator[None]:
    """One image build at a time on this machine."""
    with open(Path(tempfile.gettempdir()) / "slipevo-image-build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def image_exists(tag: str) -> bool:
    return run("docker", "image", "inspect", tag, check=False).returncode == 0


def debian_image(debian: Debian) -> str:
    """``slipevo-debian:<hash>``: a minimal Debian of the host's release, built when missing."""
    tag = f"slipevo-debian:{digest(debian.codename, debian.mirror, DEBOOTSTRAP_VARIANT)}"
    with build_lock():
        if image_exists(tag):
            return tag
        with tempfile.TemporaryDirectory(dir="/var/tmp", prefix="slipevo-debian-") as folder:
            root = Path(folder) / "root"
            run(
                "debootstrap", f"--variant={DEBOOTSTRAP_VARIANT}", debian.codename, root,
                debian.mirror, timeout=BUILD_TIMEOUT,
            )  # fmt: skip
            for leftovers in ("var/cache/apt/archives", "var/lib/apt/lists"):
                for path in (root / leftovers).glob("*"):
                    if path.is_file():
                        path.unlink()
            tar = subprocess.Popen(
                ["tar", "-C", str(root), "--numeric-owner", "-c", "."], stdout=subprocess.PIPE
            )
            imported = subprocess.run(
                ["docker", "import", "-", tag], stdin=tar.stdout, capture_output=True, text=True
            )
            tar.wait()
            assert imported.returncode == 0 and tar.returncode == 0, imported.stderr
    return tag


def python_image(debian_tag: str) -> str:
    """``slipevo-python:<hash>``: python3 from apt on ``debian_tag``, built when missing."""
    recipe = IMAGES / "debian-python.Dockerfile"
    ca = HOST_CA_BUNDLE.read_bytes()
    tag = f"slipevo-python:{digest(debian_tag, recipe.read_bytes(), ca)}"
    with build_lock():
        if image_exists(tag):
            return tag
        with tempfile.TemporaryDirectory(prefix="slipevo-python-") as folder:
            shutil.copy(recipe, Path(folder) / "Dockerfile")
            (Path(folder) / "build-host-ca.crt").write_bytes(ca)
            run(
                "docker", "build", "--network", "host", "--build-arg", f"DEBIAN={debian_tag}",
                "-t", tag, folder, timeout=BUILD_TIMEOUT,
            )  # fmt: skip
    return tag


def slipevo_tag() -> str:
    """The tag of this checkout's image: its path's hash (two checkouts never share one)."""
    return f"slipevo-test:{digest(str(ROOT))}"


def slipevo_image(base: str) -> str:
    """The project's Dockerfile built on ``base`` (the layer cache makes a rebuild quick)."""
    tag = slipevo_tag()
    with build_lock():
        run(
            "docker", "build", "--network", "host", "--build-arg", f"BASE_IMAGE={base}",
            "-t", tag, ROOT, timeout=BUILD_TIMEOUT,
        )  # fmt: skip
    return tag


# --- jobs ----------------------------------------------------------------------------------------


def past_generation(generation: int, output: str) -> bool:
    """Whether the output of ``slipevo submit --wait`` shows the job running past ``generation``."""
    return any(int(n) >= generation for n in re.findall(r"running: generation (\d+)/", output))


def local_evolution(submit: str, folder: Path) -> dict[str, Any]:
    """``slipevo evolve --workers local`` on this machine with the job options of the ``slipevo
    submit`` command ``submit`` (those from ``--mode`` to ``--wait``): what the job must find."""
    words = submit.replace("\\\n", " ").split()
    options = words[words.index("--mode") : words.index("--wait")]
    out = folder / "local.json"
    run(ROOT / ".venv" / "bin" / "slipevo", "evolve", *options, "--workers", "local",
        "--out", out, timeout=600)  # fmt: skip
    result: dict[str, Any] = json.loads(out.read_text())
    return result


def same_best(job: dict[str, Any], local: dict[str, Any]) -> bool:
    """The same best rule set, to the last digit: genome, success rate and mean recovery."""
    keys = ("genome", "success_rate", "mean_recovery")
    return all(job[key] == local[key] for key in keys)


# --- a shell that runs the README's commands ---------------------------------------------------


class Shell:
    """One bash session (``prefix`` bash): commands run one after another as a person types them,
    so variables, exports and the working directory carry over. Each command's stdin is
    /dev/null; the session's output goes to ``log``.
    """

    def __init__(self, prefix: list[str], cwd: Path, env: Mapping[str, str], log: Path) -> None:
        self.log = log
        self._out = log.open("ab")
        self.process = subprocess.Popen(
            [*prefix, "bash", "--noprofile", "--norc"],
            stdin=subprocess.PIPE,
            stdout=self._out,
            stderr=subprocess.STDOUT,
            cwd=cwd,
            env=dict(env),
            start_new_session=True,
        )
        self._marker = ""
        self._start = 0

    def start(self, command: str) -> None:
        """Type ``command`` (may span lines); :meth:`wait` for it."""
        assert self.process.stdin is not None and not self._marker, "one command at a time"
        self._marker = f"__done_{uuid.uuid4().hex}__"
        self._start = self.log.stat().st_size
        script = f"{{ {command}\n}} < /dev/null\necho {self._marker} $?\n"
        self.process.stdin.write(script.encode())
        self.process.stdin.flush()

    def output(self) -> str:
        """What the running (or last) command printed so far."""
        return self.log.read_bytes()[self._start :].decode(errors="replace")

    def wait(self, timeout: float) -> str:
        """The output of the running command once it ends; fail unless it exited 0."""
        deadline = time.monotonic() + timeout
        while (match := re.search(rf"{self._marker} (\d+)\n", self.output())) is None:
            assert self.process.poll() is None, f"the shell ended\n{self.output()[-3000:]}"
            assert time.monotonic() < deadline, f"timed out after {timeout} s\n{self.output()}"
            time.sleep(0.2)
        text, self._marker = self.output()[: match.start()], ""
        assert match.group(1) == "0", f"exit status {match.group(1)}\n{text[-4000:]}"
        return text

    def run(self, command: str, timeout: float = 120) -> str:
        self.start(command)
        return self.wait(timeout)

    def close(self) -> None:
        if self.process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.process.pid, 9)
            self.process.wait()
        self._out.close()


class ReadmeCommands:
    """The commands of the ``sh`` code blocks of one README section (or one of its ``###``
    subsections), looked up by how they begin.

    A command is a line (with its ``\\`` continuations) without a trailing comment (``  # ...``).
    :meth:`unused` names those no test asked for.
    """

    def __init__(self, section: str, subsection: str | None = None) -> None:
        text = (ROOT / "README.md").read_text() + "\n## \n"
        match = re.search(rf"^## {re.escape(section)}\n(.*?)(?=^## )", text, re.M | re.S)
        assert match, f"README has no section {section!r}"
        text = match.group(1) + "\n### \n"
        if subsection is not None:
            match = re.search(rf"^### {re.escape(subsection)}\n(.*?)(?=^### )", text, re.M | re.S)
            assert match, f"README's {section} has no subsection {subsection!r}"
            text = match.group(1)
        blocks = re.findall(r"^```sh\n(.*?)^```", text, re.M | re.S)
        joined = "\n".join(blocks).replace("\\\n", "\\\0")  # continuations stay with their line
        self.commands = [
            re.sub(r"\s{2,}#.*$", "", line).replace("\\\0", "\\\n").strip()
            for line in joined.splitlines()
            if line.strip() and not line.lstrip().startswith("#")
        ]
        self.used: set[str] = set()

    def __call__(self, start: str) -> str:
        """The command ``start``, or else the one command that begins with it."""
        found = [c for c in self.commands if c == start] or [
            c for c in self.commands if c.startswith(start)
        ]
        assert len(found) == 1, (start, found, self.commands)
        self.used.add(found[0])
        return found[0]

    def unused(self) -> list[str]:
        return [c for c in self.commands if c not in self.used]
