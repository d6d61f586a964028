"""Files that a signal cannot corrupt: write to a temporary name beside the target, then rename.

``os.replace`` is atomic on POSIX and Windows, so a reader (or a resumed run) sees either the old
file or the complete new one, never a torn one; an interrupted write leaves no temporary behind.
Every file a stiffcal run writes goes through :func:`atomic_open` (packings, run configs,
results, CSV tables, plots).
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from typing import IO, Callable, Iterator

from .errors import OutputError

_REASONS = {"ENOSPC": "no space left on the device", "EDQUOT": "disk quota exceeded",
            "EROFS": "read-only file system", "EACCES": "permission denied", "EPERM": "operation not permitted",
            "EFBIG": "file too large", "ENOENT": "no such folder"}


def os_reason(exc: OSError) -> str:
    """Why an operating-system call failed, in words (no space, read-only, permission...)."""
    return _REASONS.get(errno.errorcode.get(exc.errno or 0, ""), exc.strerror or str(exc))


def check_replaceable(path: str | os.PathLike) -> None:
    """Refuse a target that is not a regular file: the rename would replace a device (``/dev/zero``,
    ``/dev/null``), a FIFO or a socket with a file, and a folder cannot be replaced at all.

    Raises
    ------
    OutputError
        Naming the path and what it is.
    """
    import stat

    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return
    except OSError as exc:
        raise OutputError(f"cannot write {os.fspath(path)!r}: {os_reason(exc)}") from None
    if stat.S_ISREG(mode):
        return
    what = ("a folder" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode)
            else "a device")
    raise OutputError(f"cannot write {os.fspath(path)!r}: it is {what}, not a file; stiffcal writes regular files "
                      "only (to a new name, renamed over an old file)")


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", *, fsync: bool = False) -> Iterator[IO]:
    """Open a temporary file beside ``path``; when the block ends without error, rename it to ``path``.

    Parameters
    ----------
    path : str or PathLike
        The file to (re)write; its directory must exist.
    mode : {"w", "wb"}
        Text (UTF-8, ``\\n`` newlines) or binary.
    fsync : bool
        Flush the data to disk before the rename (for files a resumed run depends on).

    Raises
    ------
    OutputError
        If the directory does not exist or cannot be written, or the disk is full: the message
        names ``path`` (not the temporary) and why; the target is left untouched.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode = {mode!r} must be 'w' or 'wb'")
    target = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(target))
    check_replaceable(target)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(target)}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise OutputError(f"cannot write {target!r}: {os_reason(exc)}") from None
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8", "newline": "\n"})) as fh:
            yield fh
            if fsync:
                fh.flush()
                os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(f"cannot write {target!r}: {os_reason(exc)}") from None
        raise


def atomic_write_text(path: str | os.PathLike, text: str, *, fsync: bool = False) -> None:
    """Write ``text`` to ``path`` atomically (:func:`atomic_open`)."""
    with atomic_open(path, "w", fsync=fsync) as fh:
        fh.write(text)


def atomic_save(path: str | os.PathLike, save: Callable[[IO], None], *, fsync: bool = False) -> None:
    """Call ``save(file_object)`` on a binary temporary file and rename it to ``path``.

    For writers that take a file object: ``np.savez_compressed``, ``Figure.savefig`` (pass the
    format explicitly, since the temporary name has no meaningful extension).
    """
    with atomic_open(path, "wb", fsync=fsync) as fh:
        save(fh)
