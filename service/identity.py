"""Who holds a claim, and whether that worker is certainly gone.

A job worker's default id is ``host:pid:instance``. On Linux ``instance`` is
``<namespace>-<start>-<random>``: a hash of the machine's boot id and the PID namespace the
process runs in (two containers with one host name differ in it), the process's start time in
clock ticks since boot (a pid reused by a later process differs in it) and a few random digits
(two workers of one process differ in them). A worker that finds a running claim of its own host
and namespace whose process is not running any more — it crashed, or was killed, and the worker
now looking is often its own restart — gives the job back at once instead of waiting for the
lease to expire. A worker started with an explicit ``--worker-id``
keeps that identity across restarts: claims held under its own id when it looks for work are
orphans too, but for the jobs it runs now (a worker that runs several jobs at once holds them
all under its one id, and names them when it asks: ``Store.requeue_orphans(held=...)``).

Anything else (another host, another namespace, an id of another form) is left to the lease.
Giving a live claim back by mistake would cost repeated work, never a wrong result: every write
of a claim is fenced by its attempt number (:mod:`service.store`).
"""

from __future__ import annotations

import hashlib
import os
import socket
from uuid import uuid4

_PROC = "/proc"


def _read(path: str) -> str | None:
    try:
        with open(path) as file:
            return file.read()
    except OSError:
        return None


def namespace() -> str | None:
    """This machine's boot and this process's PID namespace, hashed (None off Linux)."""
    boot = _read(f"{_PROC}/sys/kernel/random/boot_id")
    try:
        pid_ns = os.readlink(f"{_PROC}/self/ns/pid")
    except OSError:
        return None
    if boot is None:
        return None
    return hashlib.blake2b(f"{boot.strip()}/{pid_ns}".encode(), digest_size=4).hexdigest()


def start_time(pid: int) -> str | None:
    """When process ``pid`` started, in clock ticks since boot (None: no such process)."""
    stat = _read(f"{_PROC}/{pid}/stat")
    if stat is None:
        return None
    fields = stat[stat.rfind(")") + 2 :].split()  # after "pid (comm) "
    return fields[19] if len(fields) > 19 else None  # field 22 of proc(5): starttime


def worker_id(pid: int | None = None) -> str:
    """The default id of the worker process ``pid`` (this one by default)."""
    pid = os.getpid() if pid is None else pid
    space, start = namespace(), start_time(pid)
    tail = uuid4().hex[:6]
    instance = f"{space}-{start}-{tail}" if space and start else tail
    return f"{socket.gethostname()}:{pid}:{instance}"


def is_gone(holder: str, own_id: str) -> bool:
    """Whether the worker ``holder`` of a claim has certainly ended, as seen by the worker
    ``own_id`` (its own id counts as gone: the claims it holds now it leaves out itself)."""
    if holder == own_id:
        return True
    parts = holder.rsplit(":", 2)
    if len(parts) != 3 or parts[0] != socket.gethostname() or not parts[1].isdigit():
        return False
    instance = parts[2].split("-")
    if len(instance) != 3 or instance[0] != namespace():
        return False
    return start_time(int(parts[1])) != instance[1]
