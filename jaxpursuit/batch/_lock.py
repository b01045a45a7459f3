"""The writer's lock of a checkpoint store: who holds it (pid, host, process start, boot),
whether that writer still lives, and breaking a lock left by a run that is gone."""

from __future__ import annotations

import json
import os
import pathlib
import socket
import time

LOCK = "lock"
# stores this process is writing right now (inside run_chunked): a lock of this process on
# one of these is a live writer, on any other it was left by an earlier call that failed
_ACTIVE: set[str] = set()


def _key(path) -> str:
    return os.path.abspath(os.fspath(path))


def _proc_start(pid: int) -> str | None:
    """The start time of process ``pid`` in clock ticks since boot (Linux), to tell a pid
    reused by another process from the lock's owner; ``None`` where it cannot be read."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return None


def _boot_id() -> str | None:
    try:
        with open("/proc/sys/kernel/random/boot_id") as fh:
            return fh.read().strip()
    except OSError:
        return None


def _owner() -> dict:
    pid = os.getpid()
    return {"pid": pid, "host": socket.gethostname(), "started": _proc_start(pid),
            "boot": _boot_id(), "since": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())}


def _lock_state(owner: dict | None, path: pathlib.Path) -> str:
    """``"live"`` (its process runs), ``"stale"`` (gone) or ``"unknown"`` (another host).
    An unreadable lock is stale once it is older than a few seconds (a writer that has just
    created it on a file system without hard links may not have written it yet)."""
    if owner is None:
        try:
            age = time.time() - (path / LOCK).stat().st_mtime
        except OSError:
            return "stale"
        return "live" if age < 10.0 else "stale"
    if owner.get("host") != socket.gethostname():
        return "unknown"
    boot = _boot_id()
    if owner.get("boot") and boot and owner["boot"] != boot:
        return "stale"  # written before this host rebooted
    try:
        pid = int(owner["pid"])
    except (KeyError, TypeError, ValueError):
        return "stale"
    if pid == os.getpid() and owner.get("started") == _proc_start(pid):
        return "live" if _key(path) in _ACTIVE else "stale"
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return "stale"
    except PermissionError:
        pass  # a process of another user has this pid
    started, now = owner.get("started"), _proc_start(pid)
    if started and now and started != now:
        return "stale"  # the pid now belongs to another process
    return "live"


def _read_lock(lock: pathlib.Path) -> tuple[dict | None, bytes | None]:
    try:
        raw = lock.read_bytes()
    except FileNotFoundError:
        return None, None
    try:
        owner = json.loads(raw)
        return (owner if isinstance(owner, dict) else None), raw
    except ValueError:
        return None, raw


def _who(owner: dict | None) -> str:
    if owner is None:
        return "an unreadable lock"
    return (f"pid {owner.get('pid')} on host {owner.get('host')}, since "
            f"{owner.get('since', '?')}")


def break_lock(path) -> bool:
    """Remove the lock of a checkpoint directory (the documented way out of a lock left by
    a run on another host that is gone). Never use it while that run may still write.

    Arguments:
        path: the checkpoint directory (``OUT.chunks/``).

    Returns:
        whether there was a lock to remove.
    """
    try:
        (pathlib.Path(path) / LOCK).unlink()
        return True
    except FileNotFoundError:
        return False
