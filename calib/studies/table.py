"""A resumable CSV table of study points.

One row a point, appended (and flushed) the moment the point is known, so an interrupted study
loses at most the points in flight. A rerun reads the table back and skips every point whose
*key* (the columns that define the point: dimension, size, friction, seed, ...) is already there.
Floats are written with ``repr`` so a value read back is bit-identical to the one written.
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path
from typing import Any, Iterable, Mapping

from ..errors import UsageError

#: Column types the table knows how to read back.
TYPES = {"int": int, "float": float, "str": str}


def _key_value(v: Any) -> Any:
    """A hashable, rounding-proof form of one key value (floats to 12 significant digits)."""
    if isinstance(v, float):
        return float(f"{v:.12g}")
    return v


class ResultTable:
    """Rows of a study in a CSV file.

    Parameters
    ----------
    path : path-like
        The CSV file; created with a header if it does not exist.
    columns : mapping of str to {"int", "float", "str"}
        Column names, in file order, and their types.
    key : tuple of str
        Columns that identify a point.

    Raises
    ------
    UsageError
        The file exists with another header (a table of another study or version).
    """

    def __init__(self, path: str | os.PathLike, columns: Mapping[str, str], key: tuple[str, ...]):
        self.path = Path(path)
        self.columns = dict(columns)
        bad = [c for c, t in self.columns.items() if t not in TYPES]
        if bad:
            raise ValueError(f"column type of {bad} must be one of {sorted(TYPES)}")
        missing = [k for k in key if k not in self.columns]
        if missing:
            raise ValueError(f"key columns {missing} are not table columns")
        self.key = tuple(key)
        self._rows: list[dict] = []
        self._keys: set[tuple] = set()
        if self.path.exists() and self.path.stat().st_size > 0:
            self._read()
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(self.path, "w", newline="") as fh:
                csv.writer(fh).writerow(self.columns)

    # ------------------------------------------------------------------ reading
    def _read(self) -> None:
        with open(self.path, newline="") as fh:
            reader = csv.DictReader(fh)
            header = tuple(reader.fieldnames or ())
            if header != tuple(self.columns):
                raise UsageError(f"table {self.path} has columns {list(header)}, expected {list(self.columns)}; "
                                 "write this study to another -o directory (or delete the old table)")
            for line, raw in enumerate(reader, start=2):
                try:
                    row = {c: self._parse(c, raw[c]) for c in self.columns}
                except (TypeError, ValueError) as exc:
                    raise UsageError(f"table {self.path} line {line} cannot be read ({exc}); delete that line "
                                     "to recompute the point") from None
                self._remember(row)

    def _parse(self, col: str, text: str | None) -> Any:
        if text is None:
            raise ValueError(f"column {col} is missing")
        t = self.columns[col]
        if t == "float":
            return float("nan") if text in ("", "nan") else float(text)
        return TYPES[t](text)

    def _remember(self, row: dict) -> None:
        self._rows.append(row)
        self._keys.add(self.key_of(row))

    # ------------------------------------------------------------------ public
    def key_of(self, point: Mapping[str, Any]) -> tuple:
        """The key tuple of a row or point description."""
        return tuple(_key_value(point[k]) for k in self.key)

    def has(self, point: Mapping[str, Any]) -> bool:
        """Whether the point is already in the table."""
        return self.key_of(point) in self._keys

    def append(self, row: Mapping[str, Any]) -> None:
        """Write ``row`` (every column) to the file at once and remember it."""
        missing = [c for c in self.columns if c not in row]
        if missing:
            raise ValueError(f"row lacks columns {missing}")
        clean = {c: TYPES[self.columns[c]](row[c]) for c in self.columns}
        with open(self.path, "a", newline="") as fh:
            csv.writer(fh).writerow([_text(clean[c]) for c in self.columns])
            fh.flush()
            os.fsync(fh.fileno())
        self._remember(clean)

    def rows(self, where: Iterable[Mapping[str, Any]] | None = None) -> list[dict]:
        """All rows, or those whose key is one of ``where``'s (in ``where``'s order, missing skipped)."""
        if where is None:
            return [dict(r) for r in self._rows]
        last = {self.key_of(r): r for r in self._rows}
        out = []
        for p in where:
            r = last.get(self.key_of(p))
            if r is not None:
                out.append(dict(r))
        return out

    def __len__(self) -> int:
        return len(self._rows)


def _text(v: Any) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else repr(v)
    return str(v)
