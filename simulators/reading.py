"""Input files that cannot hang a command or exhaust memory: regular files only, size-bounded reads.

Every reader of a user-named file (packing files of every format, TOML configs, run-directory
JSON) goes through :func:`read_bytes` or :func:`read_text`:

* the file is opened without blocking (``O_NONBLOCK``) and ``fstat``-ed before a byte is read, so
  a FIFO, a socket, a terminal or a character device (``/dev/zero``, ``/dev/urandom``) is refused
  at once instead of blocking forever or being read until memory runs out;
* its size, times what the caller's parsing keeps in memory per byte (``expansion``), must fit
  the memory this machine has available (:func:`simulators.resources.check_memory`, the check
  that ``--n`` gets), and no more than the size ``fstat`` reported (plus one byte, to notice a
  growing file) is ever read.

Each refusal is one line naming the file, raised as the caller's error class (``PackingFileError``
for packings, ``CalibError`` for configs) so every command answers with its own kind of message.
"""

from __future__ import annotations

import os
import stat
from typing import Any, BinaryIO

from .errors import SetupError
from .resources import check_memory

#: Memory a text reader may keep per byte of file (Python line strings, token lists, floats),
#: bytes: a bound. Measured (tracemalloc peak of ``load_packing``, 40 000 discs): 5.5 for
#: ``x y r`` text (2.3 MB), 11.7 for a LAMMPS data file (3.6 MB, its per-atom dicts).
TEXT_EXPANSION = 24.0

_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISSOCK, "a socket"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"))


def input_path(path: Any, what: str, error: type[Exception] = SetupError) -> str:
    """``path`` as a ``str`` if it is a str or PathLike naming something, else ``error`` naming ``what``."""
    if isinstance(path, bytes) or not isinstance(path, (str, os.PathLike)):
        raise error(f"{what} must be a file path (str or os.PathLike), got {type(path).__name__} {path!r:.60}")
    p = os.fspath(path)
    if not isinstance(p, str) or not p or "\x00" in p:
        raise error(f"{what} = {p!r:.60} is not a valid file path")
    return p


def _kind(mode: int) -> str:
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def open_regular(path: Any, what: str, *, error: type[Exception] = SetupError) -> tuple[BinaryIO, int]:
    """Open the regular file ``path`` for binary reading without ever blocking (module docstring).

    Returns
    -------
    file : binary file object
        Open, at offset 0; the caller closes it.
    size : int
        Its size in bytes when it was opened.

    Raises
    ------
    error
        Missing, a directory, not a regular file (FIFO, device, socket) or unreadable.
    """
    p = input_path(path, what, error)
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    except FileNotFoundError:
        raise error(f"{what} {p!r} does not exist") from None
    except IsADirectoryError:
        raise error(f"{what} {p!r} is a directory, not a file") from None
    except OSError as exc:
        raise error(f"cannot read {what} {p!r}: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
    except OSError as exc:  # pragma: no cover - fstat of an open descriptor
        os.close(fd)
        raise error(f"cannot read {what} {p!r}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        kind = _kind(st.st_mode)
        raise error(f"{what} {p!r} is a directory, not a file" if kind == "a directory"
                    else f"{what} {p!r} is {kind}, not a regular file")
    return os.fdopen(fd, "rb"), int(st.st_size)


def read_bytes(path: Any, what: str, *, error: type[Exception] = SetupError, expansion: float = 1.0) -> bytes:
    """The whole content of the regular file ``path``, read with a bound (module docstring).

    Parameters
    ----------
    path : str or PathLike
    what : str
        How messages name the file (``"packing file"``, ``"config file"``).
    error : exception class
        Raised for every refusal, with one line naming the file.
    expansion : float
        Bytes of memory the caller's parsing needs per byte of file (1: the bytes alone).

    Raises
    ------
    error
        Missing, not a regular file, unreadable, or too large for the available memory.
    """
    fh, size = open_regular(path, what, error=error)
    p = os.fspath(path)
    with fh:
        try:
            check_memory(f"reading {what} {p!r} ({size} bytes)", float(size) * max(float(expansion), 1.0))
        except SetupError as exc:
            raise error(str(exc)) from None
        try:
            data = fh.read(size + 1)
        except OSError as exc:
            raise error(f"cannot read {what} {p!r}: {exc.strerror or exc}") from None
    if len(data) > size:
        raise error(f"{what} {p!r} grew while it was read (beyond its {size} bytes); read it once it is complete")
    return data


def read_text(path: Any, what: str, *, error: type[Exception] = SetupError,
              expansion: float = TEXT_EXPANSION) -> str:
    """:func:`read_bytes` decoded as UTF-8 (a UTF-8 byte-order mark is dropped).

    Raises
    ------
    error
        As :func:`read_bytes`, or the file is not UTF-8 text (binary, UTF-16...).
    """
    data = read_bytes(path, what, error=error, expansion=expansion)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        enc = " (it looks like UTF-16)" if data[:2] in (b"\xff\xfe", b"\xfe\xff") else ""
        raise error(f"{what} {os.fspath(path)!r} is not UTF-8 text{enc}: byte {exc.start} is "
                    f"{data[exc.start:exc.start + 1]!r}") from None
    return text[1:] if text.startswith("\ufeff") else text
