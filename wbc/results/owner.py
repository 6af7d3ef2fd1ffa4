"""Owner records: who holds a temporary name or a claim, and whether that writer is still alive.

A record is a small JSON file the writer creates with ``O_EXCL`` before it makes the name it
owns. It names the writer by host, boot id, machine id, PID namespace (the inode behind
``/proc/self/ns/pid``), pid and process start time; its mtime is a heartbeat that the writer
refreshes every ``HEARTBEAT_S`` while it works (:func:`heartbeat`).

Liveness (:func:`is_stale`) never rests on a pid alone: a record of this boot and this PID
namespace is stale when no process has its pid *and* start time; any other record (another
host or container, an unreadable or torn record) is stale only when its heartbeat is older
than ``STALE_AGE``.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

HEARTBEAT_S = 30.0      # [s] how often a writer refreshes its records' mtime
STALE_AGE = 600.0       # [s] a foreign or unreadable record older than this is a dead writer's


def _read(path: str) -> str | None:
    try:
        return Path(path).read_text().strip() or None
    except OSError:
        return None


def _start_time(pid: int | str) -> str | None:
    """Start time of process ``pid`` in clock ticks since boot (``/proc/<pid>/stat`` field 22)."""
    text = _read(f"/proc/{pid}/stat")
    if text is None:
        return None
    fields = text.rsplit(")", 1)[-1].split()
    return fields[19] if len(fields) > 19 else None


def _pid_namespace() -> str | None:
    try:
        return os.readlink("/proc/self/ns/pid")
    except OSError:
        return None


def identity() -> dict:
    """This process as a record names it."""
    return {"host": socket.gethostname(), "boot_id": _read("/proc/sys/kernel/random/boot_id"),
            "machine_id": _read("/etc/machine-id"), "pid_ns": _pid_namespace(), "pid": os.getpid(),
            "start": _start_time("self")}


def create_record(path: Path, **extra) -> None:
    """Create the owner record ``path`` (``FileExistsError`` if it exists: someone else owns it).

    The record appears whole or not at all: it is written into an unnamed file of the folder
    (``O_TMPFILE``) and then linked to its name, so a writer killed in between leaves nothing, never
    an empty record (which would only go stale after ``STALE_AGE``). Where the folder's file system
    has no ``O_TMPFILE``, the record is created with ``O_EXCL`` and written at once."""
    data = (json.dumps({**identity(), **extra, "created": time.time()}) + "\n").encode()
    path = Path(path)
    try:
        fd = os.open(path.parent, os.O_TMPFILE | os.O_WRONLY, 0o644)
    except (AttributeError, OSError):               # not Linux, or a file system without it
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        return
    try:
        with os.fdopen(fd, "wb", closefd=False) as fh:
            fh.write(data)
        proc = os.open("/proc/self/fd", os.O_RDONLY | os.O_DIRECTORY)
        try:        # linkat(AT_SYMLINK_FOLLOW) of /proc/self/fd/<fd>; FileExistsError if owned already
            os.link(str(fd), path, src_dir_fd=proc, follow_symlinks=True)
        finally:
            os.close(proc)
    finally:
        os.close(fd)


def read_record(path: Path) -> dict | None:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    return data if isinstance(data, dict) else None


def _same_namespace(rec: dict, me: dict) -> bool:
    """True when ``rec``'s pid can be checked here: same boot and same PID namespace."""
    return (rec.get("boot_id") is not None and rec.get("boot_id") == me["boot_id"]
            and rec.get("pid_ns") is not None and rec.get("pid_ns") == me["pid_ns"])


def is_stale(path: Path, now: float | None = None) -> bool:
    """True when the writer of the record ``path`` is gone (see the module docstring)."""
    try:
        age = (time.time() if now is None else now) - path.lstat().st_mtime
    except FileNotFoundError:
        return False
    rec = read_record(path)
    me = identity()
    if rec is not None and _same_namespace(rec, me) and isinstance(rec.get("pid"), int):
        start = _start_time(rec["pid"])
        return start is None or start != rec.get("start")
    return age > STALE_AGE


class _Beat:
    """One daemon thread per process touching the records of this process's live writers."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.paths: dict[Path, int] = {}
        self.pid = -1

    def add(self, path: Path) -> None:
        with self.lock:
            if self.pid != os.getpid():             # first use (or the first in a forked child)
                self.pid = os.getpid()
                threading.Thread(target=self.loop, name="wbc-heartbeat", daemon=True).start()
            self.paths[path] = self.paths.get(path, 0) + 1

    def remove(self, path: Path) -> None:
        with self.lock:
            n = self.paths.pop(path, 0) - 1
            if n > 0:
                self.paths[path] = n

    def loop(self) -> None:
        pid = os.getpid()
        while self.pid == pid:
            time.sleep(HEARTBEAT_S)
            with self.lock:
                paths = list(self.paths)
            for p in paths:
                with contextlib.suppress(OSError):
                    os.utime(p)


    def after_fork(self) -> None:
        self.lock, self.paths, self.pid = threading.Lock(), {}, -1


_BEAT = _Beat()
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_BEAT.after_fork)


def hold(path: Path) -> None:
    """Keep the record ``path`` fresh (mtime every ``HEARTBEAT_S``) until :func:`unhold`."""
    _BEAT.add(path)


def unhold(path: Path) -> None:
    _BEAT.remove(path)


@contextlib.contextmanager
def heartbeat(path: Path) -> Iterator[None]:
    """Keep the record ``path`` fresh (mtime every ``HEARTBEAT_S``) while the block runs."""
    hold(path)
    try:
        yield
    finally:
        unhold(path)
