"""The lock that lets one process at a time write a bake folder.

``motes run --out DIR``, ``--force`` and ``--resume DIR`` (and
:func:`motes.bake`, :func:`motes.resume`) hold an exclusive ``flock`` on the
file ``.DIR.lock`` beside the folder for as long as they write it. A second
writer is refused at once with a ``BakeError`` naming the holder (its pid,
host and start time, which the holder writes into the lock file).

The lock is the kernel's: it goes away with the process that held it,
however that process ended (``kill -9`` included), so a stale lock file never
blocks anyone; the holder removes the file when it is done. The lock lives
beside the folder, not in it, because ``--force`` deletes the folder and
creates it again while holding the lock.

Where ``fcntl`` is missing (Windows), no lock is taken.
"""

from __future__ import annotations

import datetime
import os
import socket
import sys
import time
from pathlib import Path
from types import TracebackType

from motes._errors import BakeError

if sys.platform != "win32":
    import fcntl

__all__ = ["BakeLock", "lock_path"]


def lock_path(out: Path) -> Path:
    """The lock file of the bake folder ``out``: ``.NAME.lock`` beside it."""
    return out.parent / f".{out.name}.lock"


class BakeLock:
    """An exclusive lock on the bake folder ``out``, for a ``with`` block."""

    def __init__(self, out: Path) -> None:
        self.out = out
        # one lock per folder, whatever link or relative path names it
        self.path = lock_path(Path(os.path.realpath(out)))
        self.fd: int | None = None

    def __enter__(self) -> BakeLock:
        self.acquire()
        return self

    def __exit__(
        self, kind: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.release()

    def acquire(self) -> None:
        """Takes the lock, or raises ``BakeError`` saying who holds it."""
        if sys.platform == "win32":  # pragma: no cover - no flock there
            return
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise BakeError(f"{self.out}: cannot be written ({e.strerror})") from None
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            except OSError as e:
                raise BakeError(
                    f"{self.out}: cannot be written (its lock file {self.path.name}: {e.strerror})"
                ) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                error = self._held(fd)
                os.close(fd)
                raise error from None
            # the last holder may have removed the file between our open and our
            # lock: then we hold a lock on a file nobody else can find; try again
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        self.fd = fd
        started = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
        try:  # who holds it, for the message of a refused writer (best effort: a full disk)
            os.ftruncate(fd, 0)
            os.write(fd, f"pid {os.getpid()} on {socket.gethostname()}, since {started}".encode())
        except OSError:
            pass

    def probe(self) -> None:
        """Raises ``BakeError`` if another process holds the lock now; creates
        nothing (for checks before any work)."""
        if sys.platform == "win32":  # pragma: no cover - no flock there
            return
        try:
            fd = os.open(self.path, os.O_RDONLY | os.O_CLOEXEC)
        except OSError:
            return  # no lock file: nobody holds it
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            raise self._held(fd) from None
        finally:
            os.close(fd)

    def _held(self, fd: int) -> BakeError:
        # the holder writes who it is just after it takes the lock: give it a moment
        holder = ""
        for _ in range(50):
            holder = os.pread(fd, 1000, 0).decode("utf-8", "replace").strip()
            if holder:
                break
            time.sleep(0.01)
        return BakeError(
            f"{self.out}: another motes is writing this bake ({holder or 'another process'}); "
            "wait for it to end, or stop it"
        )

    def release(self) -> None:
        """Removes the lock file and lets the lock go."""
        if self.fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)
        except OSError:
            pass
        os.close(self.fd)
        self.fd = None
