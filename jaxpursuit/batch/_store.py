"""The chunk checkpoint store: finished chunks on disk, their identity, checksums and lock.

A store is a directory (``OUT.chunks/`` of a sweep written to ``OUT``):

- ``meta.json``: what the result depends on (the model's fingerprint, every parameter
  value, the settings, the grid, the chunk size, the package and JAX versions, the device
  platform and kind). A resume
  whose ``meta`` differs in anything is refused with the differences named, so one dataset
  never holds the cells of two computations.
- ``chunk_NNNNNN.npz``: one per finished chunk, written atomically (temporary file, fsync,
  rename) with the range of lanes it holds and a SHA-256 of its arrays. Every chunk on disk
  is verified when a run opens the store; a damaged one (truncated, empty, altered, from
  another plan) is named on stderr, deleted and recomputed with the missing ones.
- ``plan.json``: how many chunks the run has (so a launcher can name the missing ones).
- ``lock``: the writer's pid, host and start time. A second run on the same store is
  refused while the writer lives; a lock whose process is gone (same host) is taken over,
  a lock from another host is left to the user (delete ``lock``).

Nothing is created before the run starts computing (after every input is validated), and a
run that fails before it has finished a chunk removes the directory again.
"""

from __future__ import annotations

import json
import os
import pathlib
import re
import socket
import sys
import tempfile
import time

import numpy as np

from . import _distributed as _dist
from ._lock import (
    _ACTIVE,
    LOCK,
    _key,
    _lock_state,
    _owner,
    _read_lock,
    _who,
    break_lock,
)
from ._meta import _digest, _versions, differences

__all__ = ["GridError", "StoreError", "StoreLocked", "CorruptChunk", "ChunkStore",
           "missing_chunks", "break_lock"]

META, PLAN = "meta.json", "plan.json"
_SUM, _LANES = "__sha256__", "__lanes__"
_CHUNK = re.compile(r"chunk_(\d{6,})\.npz$")


class GridError(ValueError):
    """A bad grid: an empty axis, a non-positive value on a log axis, an unknown name."""


class StoreError(GridError):
    """A checkpoint store that cannot be used as asked: it belongs to another computation,
    another run holds it, or its metadata is unreadable. The message says what to do."""


class StoreLocked(StoreError):
    """Another run (its pid and host in the message) is writing the store."""


class CorruptChunk(StoreError):
    """A chunk file that does not verify (unreadable, wrong checksum, wrong lanes).

    Arguments:
        index: the chunk's index.
        file: its path.
        reason: what is wrong with it.
    """

    def __init__(self, index: int, file, reason: str):
        super().__init__(f"chunk {index} ({file}) is damaged: {reason}")
        self.index, self.file, self.reason = index, pathlib.Path(file), reason


class ChunkStore:
    """Finished chunks on disk, verified, identified by ``meta`` and guarded by a lock
    (the layout: :mod:`jaxpursuit.batch._store`).

    Creating a store only checks the directory (refusals come at once); the directory is
    created, locked and verified when :func:`~jaxpursuit.batch.run_chunked` starts, after
    it has validated its inputs.

    Arguments:
        path: the directory.
        meta: what identifies the computation (model fingerprint, parameters, settings,
            grid, chunk size); the package and JAX versions and the device platform and
            kind are added. A resume whose ``meta`` differs is refused with the
            differences named.
        resume: continue an existing directory; without it a directory holding finished
            chunks is an error (so a half-finished sweep is never overwritten by accident).
    """

    def __init__(self, path, meta: dict, resume: bool):
        self.path = pathlib.Path(path)
        self.meta = json.loads(json.dumps({**meta, "store": _versions()}, sort_keys=True,
                                          default=str))
        self.resume = bool(resume)
        self.discarded: list[CorruptChunk] = []  # chunks found damaged and recomputed
        self._plan: tuple[int, int, int] | None = None
        self._locked = False
        self._created = False
        if _dist.process_count() == 1:
            self._check(lock=True)
            return
        # several processes: process 0 checks the directory, the others follow its verdict
        # (the store is on a file system all of them see)
        key = _dist.next_key("store")
        if _dist.process_index() == 0:
            try:
                self._check(lock=True)
            except Exception as e:
                _dist.publish(key, f"{e}" or type(e).__name__)
                raise
            _dist.publish(key, "")
        else:
            err = _dist.wait_for(key)
            if err:
                raise StoreError(err)

    # -- identity ------------------------------------------------------------------------
    def _chunk_files(self) -> dict[int, pathlib.Path]:
        if not self.path.is_dir():
            return {}
        out = {}
        for f in self.path.iterdir():
            m = _CHUNK.match(f.name)
            if m:
                out[int(m.group(1))] = f
        return out

    def _check(self, lock: bool) -> None:
        """Refuse a directory held by another run, or holding chunks of an unfinished run
        without ``resume``, or of a different computation. A directory without chunks (a
        run that died before finishing one) is started afresh."""
        if not self.path.exists():
            return
        if not self.path.is_dir():
            raise StoreError(f"checkpoint path {self.path} exists and is not a directory: "
                             "move it away or choose another --out")
        if lock:
            self._refuse_if_locked()
        if not self._chunk_files():
            return
        if not self.resume:
            raise StoreError(f"checkpoint directory {self.path} exists from an unfinished "
                             "run: pass --resume (resume=True) to continue it, or delete it")
        mfile = self.path / META
        try:
            old = json.loads(mfile.read_text())
        except FileNotFoundError:
            raise StoreError(f"checkpoint directory {self.path} has chunks but no {META}: "
                             "nothing tells what computed them; delete the directory to "
                             "start over") from None
        except (OSError, ValueError) as e:
            raise StoreError(f"checkpoint metadata {mfile} is unreadable ({e}): nothing "
                             "tells what computed the chunks beside it; delete "
                             f"{self.path} to start over") from None
        if not isinstance(old, dict):
            raise StoreError(f"checkpoint metadata {mfile} is not a JSON object; delete "
                             f"{self.path} to start over")
        diff = differences(old, self.meta)
        if diff:
            raise StoreError(
                f"checkpoint directory {self.path} belongs to a different computation; "
                f"changed since its chunks were written: {'; '.join(diff)}. Resuming "
                "would mix the results of both: run the original again with --resume, or "
                f"use another --out, or delete {self.path} to start over")

    def _refuse_if_locked(self) -> None:
        owner, raw = _read_lock(self.path / LOCK)
        if raw is None:
            return
        state = _lock_state(owner, self.path)
        if state != "stale":
            raise StoreLocked(self._locked_message(owner, state))

    def _locked_message(self, owner, state: str) -> str:
        lock = self.path / LOCK
        if state == "live":
            return (f"checkpoint directory {self.path} is being written by another run "
                    f"({_who(owner)}): wait for it to finish (two writers would compute "
                    "every chunk twice); if you are sure that process writes nothing "
                    f"there, delete {lock}")
        return (f"checkpoint directory {self.path} is locked by {_who(owner)}, which this "
                f"host cannot check: if that run is still going, wait for it; if it is "
                f"gone, delete {lock} (jaxpursuit.batch.break_lock) and run again with "
                "--resume")

    # -- lock ----------------------------------------------------------------------------
    def _acquire(self) -> None:
        lock = self.path / LOCK
        blob = json.dumps(_owner(), sort_keys=True).encode()
        for _ in range(8):
            if self._create_lock(lock, blob):
                self._locked = True
                return
            owner, raw = _read_lock(lock)
            if raw is None:
                continue  # released meanwhile
            state = _lock_state(owner, self.path)
            if state != "stale":
                raise StoreLocked(self._locked_message(owner, state))
            # take the stale lock away by renaming it (atomic: of two runs doing this at
            # once only one moves it), then check that what was moved is the stale one
            aside = self.path / f"{LOCK}.stale.{os.getpid()}.{time.monotonic_ns()}"
            try:
                os.rename(lock, aside)
            except FileNotFoundError:
                continue
            if aside.read_bytes() != raw:  # another run's fresh lock: put it back
                try:
                    os.link(aside, lock)
                except OSError:
                    pass
                aside.unlink()
                continue
            aside.unlink()
            print(f"[store] {self.path}: took over the lock of {_who(owner)}, which is no "
                  "longer running", file=sys.stderr, flush=True)
        raise StoreLocked(f"checkpoint directory {self.path}: could not take its lock "
                          f"{lock} (other runs keep taking it): run one writer at a time")

    def _create_lock(self, lock: pathlib.Path, blob: bytes) -> bool:
        """Create ``lock`` with its content in one step (a hard link of a complete file),
        ``False`` if it exists; ``O_EXCL`` where the file system has no hard links."""
        fd, tmp = tempfile.mkstemp(dir=self.path, prefix=".lock.", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(blob)
        try:
            os.link(tmp, lock)
            return True
        except FileExistsError:
            return False
        except OSError:
            try:
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                return False
            with os.fdopen(fd, "wb") as fh:
                fh.write(blob)
            return True
        finally:
            pathlib.Path(tmp).unlink(missing_ok=True)

    def end_run(self) -> None:
        """The run that opened the store has returned (or failed): from now on a lock of
        this process on it is one that an earlier call left, not a live writer."""
        _ACTIVE.discard(_key(self.path))

    def release(self) -> None:
        """Give the lock back (when this process holds it)."""
        self.end_run()
        if not self._locked:
            return
        self._locked = False
        owner, _ = _read_lock(self.path / LOCK)
        if owner and owner.get("pid") == os.getpid() \
                and owner.get("host") == socket.gethostname():
            (self.path / LOCK).unlink(missing_ok=True)

    # -- a run ---------------------------------------------------------------------------
    def begin(self, n_chunks: int, n_lanes: int, chunk: int) -> dict[int, dict]:
        """Create (or reopen) the directory for a run of ``n_chunks`` chunks of ``chunk``
        lanes (``n_lanes`` in all): take the lock, check the directory again under it,
        write ``meta.json`` and ``plan.json``, and verify every chunk on disk (a damaged
        one is named on stderr and deleted, so the run recomputes it).

        Returns:
            chunk index -> its verified arrays, for the chunks already done.
        """
        self._plan = (int(n_chunks), int(n_lanes), int(chunk))
        self._created = not self.path.exists()
        self.path.mkdir(parents=True, exist_ok=True)
        try:
            self._acquire()
        except BaseException:
            if self._created:
                try:
                    self.path.rmdir()
                except OSError:
                    pass
            raise
        _ACTIVE.add(_key(self.path))
        try:
            self._check(lock=False)
            files = self._chunk_files()
            if not files:
                self._atomic_write(self.path / META,
                                   json.dumps(self.meta, sort_keys=True, indent=1).encode())
            for f in self.path.iterdir():  # writes a killed run left unfinished
                if f.name.endswith(".tmp") and not f.name.startswith(".lock."):
                    f.unlink(missing_ok=True)
            self.write_plan(n_chunks, n_lanes)
            done, self.discarded = {}, []
            for i, f in sorted(files.items()):
                try:
                    if i >= n_chunks:
                        raise CorruptChunk(i, f, f"the run has only {n_chunks} chunks")
                    done[i] = self.load(i)
                except CorruptChunk as e:
                    self.discarded.append(e)
                    f.unlink(missing_ok=True)
                    print(f"[store] {e}; deleted, it is computed again", file=sys.stderr,
                          flush=True)
            return done
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        """After a failed run: give the lock back, and remove the directory when it holds
        no finished chunk (nothing to resume), so a corrected run starts afresh. Only the
        store's own files are removed; a directory with other files in it is kept."""
        try:
            if self._locked and self.path.is_dir() and not self._chunk_files():
                for f in list(self.path.iterdir()):
                    if f.name in (META, PLAN) or (f.name.endswith(".tmp")
                                                  and not f.name.startswith(".lock.")):
                        f.unlink(missing_ok=True)
                self.release()
                try:
                    self.path.rmdir()
                except OSError:
                    pass
        finally:
            self.release()

    def write_plan(self, n_chunks: int, n_lanes: int) -> None:
        """``plan.json``: how many chunks the run has (so a launcher can name the missing
        ones); not part of ``meta`` and the same for any number of processes or devices."""
        self._atomic_write(self.path / PLAN,
                           json.dumps({"n_chunks": n_chunks, "n_lanes": n_lanes}).encode())

    # -- chunks --------------------------------------------------------------------------
    def _file(self, i: int) -> pathlib.Path:
        return self.path / f"chunk_{i:06d}.npz"

    def _lanes(self, i: int) -> list[int] | None:
        if self._plan is None:
            return None
        _, n, c = self._plan
        return [i * c, min((i + 1) * c, n)]

    def has(self, i: int) -> bool:
        return self._file(i).exists()

    def load(self, i: int) -> dict:
        """Chunk ``i``'s arrays, verified (zip CRCs, the SHA-256 of its arrays, its lanes);
        :class:`CorruptChunk` naming the file and the fault otherwise."""
        f = self._file(i)
        try:
            with np.load(f, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except FileNotFoundError:
            raise
        except Exception as e:  # truncated or empty zip, bad CRC, not an npz at all
            size = f.stat().st_size if f.exists() else 0
            raise CorruptChunk(i, f, f"unreadable ({size} bytes; {type(e).__name__}: "
                               f"{e})") from None
        digest, lanes = data.pop(_SUM, None), data.pop(_LANES, None)
        if digest is None or lanes is None:
            raise CorruptChunk(i, f, "it has no checksum (not written by this store)")
        if str(digest) != _digest(data):
            raise CorruptChunk(i, f, "its checksum does not match its contents")
        want = self._lanes(i)
        if want is not None:
            got = [int(v) for v in np.asarray(lanes).ravel()]
            if got != want:
                raise CorruptChunk(i, f, f"it holds lanes {got[0]}..{got[-1]}, the plan "
                                   f"puts lanes {want[0]}..{want[1]} in it")
            bad = [k for k, v in data.items() if np.ndim(v) < 1 or len(v) != want[1] - want[0]]
            if bad:
                raise CorruptChunk(i, f, f"array {bad[0]!r} does not have "
                                   f"{want[1] - want[0]} lanes")
        return data

    def save(self, i: int, data: dict) -> None:
        """Write chunk ``i`` atomically (temporary file, fsync, rename) with its lanes and
        the SHA-256 of its arrays."""
        data = {k: np.asarray(v) for k, v in data.items()}
        lanes = self._lanes(i) or [-1, -1]
        fd, tmp = tempfile.mkstemp(dir=self.path, prefix=".chunk.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, **data, **{_SUM: np.array(_digest(data)),
                                        _LANES: np.array(lanes, dtype=np.int64)})
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, self._file(i))
        except BaseException:
            pathlib.Path(tmp).unlink(missing_ok=True)
            raise

    def discard(self, i: int) -> None:
        self._file(i).unlink(missing_ok=True)

    def _atomic_write(self, path, blob: bytes) -> None:
        fd, tmp = tempfile.mkstemp(dir=self.path, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(blob)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)

    def missing(self, n_chunks: int) -> list[int]:
        return [i for i in range(n_chunks) if not self.has(i)]

    def remove(self) -> None:
        """Delete the directory (the result is written): chunks, metadata and lock."""
        self.end_run()
        self._locked = False
        for f in self.path.iterdir():
            f.unlink()
        self.path.rmdir()


def missing_chunks(path) -> list[int] | None:
    """The chunks a checkpoint directory still lacks (``None`` if it has no plan yet).

    Arguments:
        path: a checkpoint directory (``OUT.chunks/`` of a sweep written to ``OUT``).

    Returns:
        the sorted indices of the chunks without a ``chunk_NNNNNN.npz`` file (empty when the
        run is complete), or ``None`` when the directory has no readable ``plan.json``.
        Files are not verified here; a resumed run verifies them.
    """
    path = pathlib.Path(path)
    try:
        n = json.loads((path / PLAN).read_text())["n_chunks"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return [i for i in range(n) if not (path / f"chunk_{i:06d}.npz").exists()]
