"""A calibration's run directory: what survives an interruption.

Files
-----
``config.json``
    The settings of the run (what ``--resume`` reuses).
``history.csv``
    One row per evaluation (:data:`calib.result.HISTORY_COLUMNS`), appended and flushed as soon
    as it is known.
``packing.npz``
    The packing of a ``retest`` run, so a resumed run tests the very same packing.
``result.json``, ``convergence.png``, ``stress_strain.png``, ``curves.csv``
    Written at the end.

Resuming replays the (deterministic) method; evaluations whose ``(kn, ks)`` are already in the
history are read back instead of being run again (floats are written with 17 significant
digits, so they round-trip exactly).
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

from .errors import RunDirectoryError
from .result import HISTORY_COLUMNS, Evaluation


class RunDirectory:
    """Reads and writes the files of one calibration run.

    Parameters
    ----------
    path : str or Path
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)

    # ----------------------------------------------------------------- creation / resumption
    def create(self, config: dict) -> None:
        """Start a new run; refuses a directory that already holds a history."""
        if self.history_file.exists():
            raise RunDirectoryError(f"run directory {str(self.path)!r} already holds a run; "
                                    f"resume it with --resume {self.path} or choose another -o")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            self.config_file.write_text(json.dumps(config, indent=2, default=str))
            with open(self.history_file, "w", newline="") as fh:
                csv.writer(fh).writerow(HISTORY_COLUMNS)
        except OSError as exc:
            raise RunDirectoryError(f"cannot write run directory {str(self.path)!r}: {exc}") from None

    def read_config(self) -> dict:
        """The settings of an existing run."""
        if not self.config_file.exists():
            raise RunDirectoryError(f"{str(self.path)!r} is not a stiffcal run directory (no config.json)")
        try:
            return json.loads(self.config_file.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise RunDirectoryError(f"cannot read {str(self.config_file)!r}: {exc}") from None

    def read_history(self) -> list[Evaluation]:
        """Evaluations recorded so far, in order."""
        if not self.history_file.exists():
            return []
        out = []
        try:
            with open(self.history_file, newline="") as fh:
                for row in csv.DictReader(fh):
                    vals = {k: (int(row[k]) if k in ("index", "contacts") else float(row[k]))
                            for k in HISTORY_COLUMNS}
                    out.append(Evaluation(**vals))
        except (OSError, KeyError, ValueError) as exc:
            raise RunDirectoryError(f"cannot read history {str(self.history_file)!r}: {exc}") from None
        return out

    # ----------------------------------------------------------------- during the run
    def append(self, ev: Evaluation) -> None:
        """Append one evaluation to the history and flush it to disk."""
        with open(self.history_file, "a", newline="") as fh:
            csv.writer(fh).writerow([_fmt(getattr(ev, k)) for k in HISTORY_COLUMNS])
            fh.flush()
            os.fsync(fh.fileno())

    def write_result(self, result: dict) -> None:
        self.result_file.write_text(json.dumps(result, indent=2, default=_json_default))

    # ----------------------------------------------------------------- names
    @property
    def config_file(self) -> Path:
        return self.path / "config.json"

    @property
    def history_file(self) -> Path:
        return self.path / "history.csv"

    @property
    def packing_file(self) -> Path:
        return self.path / "packing.npz"

    @property
    def result_file(self) -> Path:
        return self.path / "result.json"


def _fmt(v) -> str:
    return repr(float(v)) if isinstance(v, float) else str(v)


def _json_default(o):
    try:
        return float(o)
    except (TypeError, ValueError):
        return str(o)
