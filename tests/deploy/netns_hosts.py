"""Test "hosts" on one machine: network namespaces joined by a bridge, no Docker.

Each host is a namespace with loopback and one interface (``eth0``, its own address in
:data:`SUBNET`, a default route through it so programs find that address as a real machine's
own), a /tmp and process ids of its own (mount and PID namespaces: :meth:`Host.prefix`). The
bridge lives in a namespace of its own (the "switch"), so the machine's root namespace gets no
interface, address or route: what the hosts send stays between them. Every process of a host
runs in its namespace; :meth:`Network.close` kills every process of every namespace and deletes
them, which also removes the veth pairs and the bridge. Namespaces left by a test run that was
killed are removed by the next one.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import time
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from deploy_helpers import Shell, run

SUBNET = "10.77.0"  # /24, only inside the test's namespaces
PREFIX = "slipevo-"


def netns_missing() -> str | None:
    """Why namespaces cannot be made here, or None."""
    if os.geteuid() != 0:
        return "network namespaces need root (ip netns add)"
    probe = f"{PREFIX}probe-{uuid.uuid4().hex[:6]}"
    try:
        made = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    except FileNotFoundError:
        return "iproute2 (ip) is not installed (.ci/run installs it)"
    if made.returncode != 0:
        return f"`ip netns add` failed: {made.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return None


@dataclass
class Host:
    """One namespace: its name, address and the shells (terminals) opened on it."""

    namespace: str
    address: str
    env: dict[str, str]
    folder: Path
    shells: list[Shell] = field(default_factory=list)

    def prefix(self) -> list[str]:
        """What runs a command on this host: in its network namespace, with a /tmp and process
        ids of its own, as on a machine of its own (a Ray node keeps its sockets under a path in
        /tmp that is the same on every node, and a Ray driver looks for its node among the
        processes it sees). Each call is a new process-id namespace: what must see each other's
        processes runs from one shell."""
        tmp = self.folder / "tmp"
        if not tmp.exists():
            tmp.mkdir()
            tmp.chmod(0o1777)
        mount = 'mount --bind "$0" /tmp && exec "$@"'
        unshare = ["unshare", "--mount", "--propagation", "private", "--pid", "--fork",
                   "--mount-proc"]  # fmt: skip
        return ["ip", "netns", "exec", self.namespace, *unshare, "sh", "-c", mount, str(tmp)]

    def shell(self) -> Shell:
        """A new bash session on this host (its environment, its folder)."""
        opened = Shell(
            self.prefix(), self.folder, self.env, self.folder / f"shell-{len(self.shells)}.log"
        )
        self.shells.append(opened)
        return opened

    def run(self, *args: str | Path, timeout: float = 120, check: bool = True) -> str:
        """A command on this host; its stdout (fail if it exits non-zero, unless not ``check``)."""
        done = run(*self.prefix(), *args, env=self.env, cwd=self.folder, timeout=timeout,
                   check=check)  # fmt: skip
        return done.stdout

    def pids(self) -> list[int]:
        out = subprocess.run(["ip", "netns", "pids", self.namespace], capture_output=True)
        return [int(p) for p in out.stdout.split()]

    def kill(self) -> None:
        """Kill every process on this host at once (SIGKILL), as a host that dies."""
        for _ in range(50):  # processes may fork while they are being killed
            pids = self.pids()
            if not pids:
                return
            for pid in pids:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
            time.sleep(0.1)
        raise AssertionError(f"processes of {self.namespace} survive SIGKILL: {self.pids()}")


class Network:
    """Hosts on one bridge; ``env`` is every host's environment (``HOST_ENV`` vars added)."""

    def __init__(self, folder: Path, env: Mapping[str, str]) -> None:
        self.tag = f"{PREFIX}{os.getpid()}-{uuid.uuid4().hex[:4]}"
        self.folder = folder
        self.env = dict(env)
        self.hosts: dict[str, Host] = {}
        self.switch = f"{self.tag}-switch"
        self._namespaces: list[str] = []

    def start(self) -> None:
        """The switch: a namespace with the bridge (:meth:`close` undoes even a partial start)."""
        remove_stale_namespaces()
        self._add_namespace(self.switch)
        run("ip", "-n", self.switch, "link", "add", "br0", "type", "bridge")
        run("ip", "-n", self.switch, "link", "set", "br0", "up")

    def _add_namespace(self, name: str) -> None:
        run("ip", "netns", "add", name)
        self._namespaces.append(name)
        run("ip", "-n", name, "link", "set", "lo", "up")

    def add(self, name: str, env: Mapping[str, str] | None = None) -> Host:
        """A new host on the bridge, with the next address of :data:`SUBNET`."""
        folder = self.folder / name
        folder.mkdir()
        host = Host(f"{self.tag}-{name}", f"{SUBNET}.{10 + len(self.hosts)}",
                    {**self.env, **(env or {})}, folder)  # fmt: skip
        port = f"v{len(self.hosts)}"
        self.hosts[name] = host  # killed and deleted by close() from here on
        self._add_namespace(host.namespace)
        run("ip", "link", "add", "eth0", "netns", host.namespace, "type", "veth",
            "peer", "name", port, "netns", self.switch)  # fmt: skip
        run("ip", "-n", self.switch, "link", "set", port, "master", "br0", "up")
        run("ip", "-n", host.namespace, "addr", "add", f"{host.address}/24", "dev", "eth0")
        run("ip", "-n", host.namespace, "link", "set", "eth0", "up")
        run("ip", "-n", host.namespace, "route", "add", "default", "dev", "eth0")
        return host

    def logs(self) -> str:
        """The end of what every shell of every host printed (for failure messages)."""
        return "\n".join(
            f"--- {name}: {opened.log.name}\n{opened.log.read_text(errors='replace')[-3000:]}"
            for name, host in self.hosts.items()
            for opened in host.shells
        )

    def close(self) -> None:
        """Kill every process of every host, close the shells, delete every namespace."""
        for host in self.hosts.values():
            host.kill()
            for opened in host.shells:
                opened.close()
        for name in reversed(self._namespaces):
            subprocess.run(["ip", "netns", "del", name], capture_output=True)
        left = [n for n in namespaces() if n in self._namespaces]
        assert not left, f"namespaces left behind: {left}"


def namespaces() -> list[str]:
    out = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    return [line.split()[0] for line in out.splitlines() if line.strip()]


def remove_stale_namespaces() -> None:
    """Delete this suite's namespaces whose test process is gone (a run that was killed)."""
    for name in namespaces():
        match = re.fullmatch(rf"{PREFIX}(\d+)-[0-9a-f]{{4}}-\w+", name)
        if match is None or Path(f"/proc/{match.group(1)}").exists():
            continue
        for pid in subprocess.run(
            ["ip", "netns", "pids", name], capture_output=True
        ).stdout.split():
            with contextlib.suppress(ProcessLookupError):
                os.kill(int(pid), signal.SIGKILL)
        subprocess.run(["ip", "netns", "del", name], capture_output=True)
