"""One writer per run directory: an exclusive lock that no crash leaves behind.

A run directory (a calibration's, or an ensemble's) is written by one process at a time. The
lock is an advisory ``fcntl.flock`` on ``DIR/.lock``: it belongs to the open file, so the kernel
releases it when the process ends, however it ends (``kill -9`` included), and a lock is never
stale. The file holds the holder's process id and command line, for the refusal message of a
second writer; its content means nothing once the lock is free.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from .errors import RunDirectoryError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: runs are not protected against a second writer
    fcntl = None

LOCK_NAME = ".lock"


class RunLock:
    """The exclusive lock of the directory ``folder`` (which must exist to be locked).

    Parameters
    ----------
    folder : path-like
    what : str
        How a refusal names the directory (``"run directory"``, ``"ensemble"``).
    """

    def __init__(self, folder: str | os.PathLike, what: str = "run directory"):
        self.folder = Path(folder)
        self.what = what
        self._fd: int | None = None

    @property
    def file(self) -> Path:
        return self.folder / LOCK_NAME

    @property
    def held(self) -> bool:
        """Whether this object holds the lock."""
        return self._fd is not None

    def acquire(self) -> None:
        """Take the lock, or refuse at once (no waiting) naming the process that holds it.

        Idempotent for the object that holds it.

        Raises
        ------
        RunDirectoryError
            Another process (or another object of this process) holds the lock, or the lock file
            cannot be created.
        """
        if self._fd is not None or fcntl is None:
            return
        try:
            fd = os.open(self.file, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise RunDirectoryError(f"cannot lock {self.what} {str(self.folder)!r}: {exc.strerror} "
                                    f"({str(self.file)!r})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = _read_holder(fd)
            os.close(fd)
            raise RunDirectoryError(
                f"{self.what} {str(self.folder)!r} is in use by {holder}; two writers would mix their "
                "evaluations: wait for it to finish (or stop it), or choose another -o") from None
        try:  # who holds it, for a second writer's message: best effort (a full disk still locks)
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n{' '.join(sys.argv)[:500]}\n".encode("utf-8", "replace"))
        except OSError:
            pass
        self._fd = fd

    def release(self) -> None:
        """Give the lock up (the file stays; an unlocked file is free)."""
        if self._fd is not None:
            fd, self._fd = self._fd, None
            os.close(fd)  # closing the only descriptor of the open file releases the flock


def _read_holder(fd: int) -> str:
    """``process 1234 (stiffcal calibrate ...)`` from the lock file, or ``another process``."""
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        pid, _, cmd = os.read(fd, 1024).decode("utf-8", "replace").partition("\n")
    except OSError:
        return "another process"
    pid, cmd = pid.strip(), cmd.strip()
    if not pid.isdigit():
        return "another process"
    return f"process {pid}" + (f" ({cmd})" if cmd else "")
