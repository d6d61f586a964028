"""File plumbing shared by every packing format: atomic writes and numbered text lines.

Every writer goes through :func:`atomic_open` (the project's one mechanism,
:mod:`simulators.atomic`): the data goes to a temporary file in the target's own directory, which
is renamed over the target only once it is complete, so an interrupted or failed write never
leaves a half-written file behind, and never the temporary either.
"""

from __future__ import annotations

import contextlib
import os
from typing import IO, Iterator

from ..atomic import atomic_open as _atomic_open
from ..errors import PackingFileError
from ..reading import TEXT_EXPANSION, read_bytes


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w") -> Iterator[IO]:
    """:func:`simulators.atomic.atomic_open` for packing files: a missing directory is a
    :class:`PackingFileError` naming the file.

    Parameters
    ----------
    path : str or PathLike
        The file to (re)write. Its directory must exist.
    mode : str
        ``"w"`` (text, UTF-8) or ``"wb"``.
    """
    target = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(target))
    if not os.path.isdir(folder):
        raise PackingFileError(f"cannot write {target!r}: its directory {folder!r} does not exist")
    with _atomic_open(target, mode) as fh:
        yield fh


def read_lines(path: str) -> list[str]:
    """All lines of a text file (newlines stripped); a clear error if it is not text.

    Read through :func:`simulators.reading.read_text`: a regular file only, never blocking, its
    size bounded by the available memory.

    Raises
    ------
    PackingFileError
        If the file is missing, a directory, not a regular file (FIFO, device), too large,
        unreadable or not UTF-8/ASCII text.
    """
    data = read_bytes(path, "packing file", error=PackingFileError, expansion=TEXT_EXPANSION)
    try:
        return data.decode("utf-8").splitlines()
    except UnicodeDecodeError:
        raise PackingFileError(f"packing file {path!r} is neither a .npz packing nor text") from None


def line_error(path: str, lineno: int, expected: str, got: str) -> PackingFileError:
    """``PackingFileError`` naming the file, the 1-based line number, what was expected and found."""
    shown = got.strip()
    if len(shown) > 60:
        shown = shown[:57] + "..."
    return PackingFileError(f"{path}: line {lineno}: expected {expected}, got {shown!r}")


def parse_floats(path: str, lineno: int, tokens: list[str], expected: str) -> list[float]:
    """``tokens`` as floats, or :func:`line_error` naming the line."""
    try:
        return [float(t) for t in tokens]
    except ValueError:
        raise line_error(path, lineno, expected, " ".join(tokens)) from None
