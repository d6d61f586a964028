"""A calibration's run directory: what survives an interruption, and what a resume must match.

Files
-----
``config.json``
    The settings of the run (packing paths absolute), the case, the run's identity (``run_id``,
    made when the run is created) and the content hashes of the settings and of every packing
    the run depends on (``inputs``). ``--resume`` reuses the settings and refuses to go on if the
    settings were edited or a packing changed since.
``history.csv``
    One row per evaluation (:data:`calib.result.HISTORY_COLUMNS`, then ``digest``), appended,
    flushed and fsynced as soon as it is known. ``digest`` chains the rows to each other and to
    the run: the SHA-256 (16 hex digits) of the previous row's digest (the ``run_id`` for the
    first row) and of the row's own text, so an edited row, rows of another run, or a
    ``config.json`` copied from another run are refused on resume, naming the file and line. A
    torn last row (the run was killed mid-write) is dropped on resume, with a warning, and that
    evaluation is run again.
``packing.npz``
    The packing a ``retest`` run compacted, so a resumed run tests the very same packing; its
    hash is in ``config.json``, and a ``packing.npz`` the config does not know is refused.
``.lock``
    The lock of the one process writing the run (:mod:`calib.runlock`); free when no process is.
``result.json``, ``convergence.png``, ``stress_strain.png``, ``curves.csv``
    Written when the run ends (converged or not); not after an interruption.

Every file but the appended history is written to a temporary name and renamed
(:mod:`simulators.atomic`), so no signal leaves a torn file. Resuming replays the
(deterministic) method; evaluations whose ``(kn, ks)`` are already in the history are read back
instead of being run again (floats are written with 17 significant digits, so they round-trip
exactly).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import logging
import os
import uuid
from pathlib import Path
from typing import Any

from simulators.atomic import atomic_write_text
from simulators.atomic import os_reason as _why
from simulators.io import packing_digest as file_sha256, write_npz

from .errors import RunDirectoryError
from .result import HISTORY_COLUMNS, Evaluation
from .runlock import LOCK_NAME, RunLock

log = logging.getLogger(__name__)

#: Version of the ``config.json`` layout (1: settings only; 2: with case and input hashes;
#: 3: with the run's identity, whose digests chain the history rows).
CONFIG_VERSION = 3

#: The columns of ``history.csv``: an :class:`Evaluation`, then the row's chained digest.
FILE_COLUMNS = HISTORY_COLUMNS + ("digest",)

#: Files of a run directory that a command's output may never replace (besides ``contact_model.*``).
RUN_FILES = ("config.json", "history.csv", "packing.npz", "result.json", "convergence.png", "stress_strain.png",
             "curves.csv", "curves.png", "scan.json", "scan.png", "ensemble_config.json", "ensemble.json",
             "ensemble.png", LOCK_NAME)


def row_digest(previous: str, row_text: str) -> str:
    """The ``digest`` of a history row: SHA-256 of the previous digest and the row (16 hex digits)."""
    return hashlib.sha256(f"{previous}\n{row_text}".encode()).hexdigest()[:16]


def settings_sha256(settings: dict) -> str:
    """Hex SHA-256 of a settings dict in canonical JSON (sorted keys)."""
    return hashlib.sha256(json.dumps(settings, sort_keys=True, default=str).encode()).hexdigest()


def _csv_line(values) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(values)
    return buf.getvalue()


class RunDirectory:
    """Reads and writes the files of one calibration run.

    Parameters
    ----------
    path : str or Path
    ensemble_member : bool
        The run is a seed of an ensemble whose process (this one's parent) holds the ensemble's
        lock; otherwise a seed's run also takes its ensemble's lock, so that it is not resumed
        while the ensemble runs.
    """

    def __init__(self, path: str | os.PathLike, ensemble_member: bool = False):
        self.path = Path(path)
        self.ensemble_member = ensemble_member
        self._lock = RunLock(self.path)
        self._ensemble_lock: RunLock | None = None
        self._created: list[Path] = []  # folders this object made (removed again by discard_new)
        self._run_id: str | None = None
        self._columns: tuple[str, ...] = FILE_COLUMNS
        self._last_digest: str | None = None

    # ----------------------------------------------------------------- the one writer
    def lock(self) -> None:
        """Create the folder if needed and take its exclusive lock (and its ensemble's, for a seed).

        Raises
        ------
        RunDirectoryError
            Another process writes the run (or its ensemble), or the folder cannot be made.
        """
        if self._lock.held:
            return
        self.check_new_location()
        self._make_folder()
        self._lock.acquire()
        if not self.ensemble_member and (self.path.parent / "ensemble_config.json").exists():
            parent = RunLock(self.path.parent, "ensemble")
            try:
                parent.acquire()
            except RunDirectoryError as exc:
                self.release()
                raise RunDirectoryError(f"{str(self.path)!r} is a seed of the ensemble in {str(self.path.parent)!r}, "
                                        f"which is running: {exc}") from None
            self._ensemble_lock = parent

    def _make_folder(self) -> None:
        """Create the run's folder (and its parents) if missing, remembering which (:meth:`discard_new`)."""
        if self.path.exists():
            return
        missing = [p for p in (self.path, *self.path.parents) if not p.exists()]
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RunDirectoryError(f"cannot create run directory {str(self.path)!r}: {_why(exc)}") from None
        self._created = missing

    def release(self) -> None:
        """Give the lock(s) up; the process's end does the same."""
        self._lock.release()
        if self._ensemble_lock is not None:
            self._ensemble_lock.release()
            self._ensemble_lock = None

    # ----------------------------------------------------------------- creation / resumption
    def holds_run(self) -> bool:
        """Whether a run was started here (a config or a history exists)."""
        return self.config_file.exists() or self.history_file.exists()

    def check_new_location(self) -> None:
        """Refuse a path that cannot be a run directory (a file, or under one)."""
        if self.path.exists() and not self.path.is_dir():
            raise RunDirectoryError(f"run directory {str(self.path)!r} is an existing file; choose another -o")
        for parent in self.path.parents:
            if parent.exists():
                if not parent.is_dir():
                    raise RunDirectoryError(f"run directory {str(self.path)!r}: {str(parent)!r} is a file")
                break

    def check_new(self) -> None:
        """Refuse a directory that cannot hold a new run (called before anything is created)."""
        self.check_new_location()
        if self.holds_run():
            raise RunDirectoryError(f"run directory {str(self.path)!r} already holds a run; "
                                    f"resume it with --resume {self.path} or choose another -o")

    def create(self, settings: dict, case: str | None = None, packing: str | None = None) -> None:
        """Start a new run: ``config.json`` with the input hashes, and a ``history.csv`` header.

        Parameters
        ----------
        settings : dict
            :meth:`calib.settings.Settings.as_dict` (packing path already absolute).
        case : str or None
            The preset the settings came from.
        packing : str or None
            A packing file the run takes as input; its hash is recorded.
        """
        self.check_new()
        inputs: dict[str, Any] = {"settings_sha256": settings_sha256(settings)}
        if packing:
            inputs["packing_sha256"] = file_sha256(packing)
        run_id = uuid.uuid4().hex
        config = {"version": CONFIG_VERSION, "run_id": run_id, "settings": settings, "case": case, "inputs": inputs}
        self._make_folder()
        try:
            self._write_config(config)
            atomic_write_text(self.history_file, _csv_line(FILE_COLUMNS), fsync=True)
        except OSError as exc:
            raise RunDirectoryError(f"cannot write run directory {str(self.path)!r}: {_why(exc)}") from None
        self._run_id, self._columns, self._last_digest = run_id, FILE_COLUMNS, run_id

    def discard_new(self) -> None:
        """Remove a run directory :meth:`create` just made, before any evaluation was recorded.

        Only the files a new run writes are removed (``config.json``, the header-only
        ``history.csv``, ``packing.npz``), and the folder if that leaves it empty; a history with
        rows is never touched.
        """
        try:
            if self.read_history():
                return
        except RunDirectoryError:
            return
        for f in (self.config_file, self.history_file, self.packing_file, self.path / LOCK_NAME):
            if f.exists():
                f.unlink()
        self.release()
        # the run's folder, then the parents this object made (e.g. runs/), each only when empty
        for folder in dict.fromkeys([self.path, *self._created]):
            try:
                folder.rmdir()
            except OSError:
                break

    def _write_config(self, config: dict) -> None:
        atomic_write_text(self.config_file, json.dumps(config, indent=2, default=str), fsync=True)

    def read_config(self) -> dict:
        """The config of an existing run (not yet checked against its inputs)."""
        if not self.config_file.exists():
            raise RunDirectoryError(f"{str(self.path)!r} is not a stiffcal run directory (no config.json)")
        from .records import read_json_object

        # a regular file of bounded size (a FIFO would block), a JSON object, any nesting refused by name
        cfg = read_json_object(self.config_file, "config file")
        if not isinstance(cfg.get("settings"), dict):
            raise RunDirectoryError(f"{str(self.config_file)!r} holds no 'settings' object; it was not "
                                    "written by stiffcal calibrate")
        for key, kind in (("inputs", dict), ("run_id", str), ("case", str)):
            if cfg.get(key) is not None and not isinstance(cfg[key], kind):
                raise RunDirectoryError(f"{str(self.config_file)!r}: {key} = {cfg[key]!r} is not a "
                                        f"{kind.__name__}; the file was not written by stiffcal calibrate")
        if "run_id" in cfg:
            self._run_id = cfg["run_id"]
        return cfg

    def check_inputs(self, cfg: dict) -> None:
        """Refuse to resume when the settings were edited or a packing changed since the run began.

        Raises
        ------
        RunDirectoryError
            Naming what changed.
        """
        inputs = cfg.get("inputs")
        if inputs is None:  # a run directory from before the hashes were recorded
            log.warning("%s records no input hashes (an older stiffcal wrote it); resuming without "
                        "checking that its settings and packing are unchanged", self.config_file)
            return
        s = cfg["settings"]
        if cfg.get("run_id") is None:
            log.warning("%s records no run identity (an older stiffcal wrote it); its history rows are "
                        "not checked against it", self.config_file)
        if settings_sha256(s) != inputs.get("settings_sha256"):
            raise RunDirectoryError(
                f"the settings in {str(self.config_file)!r} were edited after the run started (their hash "
                "changed); resuming would mix two calibrations in one history: start a new run with -o")
        if s.get("packing"):
            self._check_file(s["packing"], inputs.get("packing_sha256"), "the packing given with --packing")
        if inputs.get("run_packing_sha256"):
            self._check_file(self.packing_file, inputs["run_packing_sha256"], "the run's compacted packing")
        elif self.packing_file.exists() and cfg.get("run_id") is not None:
            raise RunDirectoryError(
                f"{str(self.packing_file)!r} is not the packing of the run in {str(self.config_file)!r} (the "
                "config records no packing of its own): the files come from two runs; start a new run with -o")
        self.read_history()  # rows of another run, or edited ones, are refused now, before any work

    @staticmethod
    def _check_file(path, sha: str | None, what: str) -> None:
        if not os.path.exists(path):
            raise RunDirectoryError(f"{what}, {str(path)!r}, no longer exists; the run cannot be resumed on it")
        if sha is not None and file_sha256(path) != sha:
            raise RunDirectoryError(f"{what}, {str(path)!r}, changed since the run started (its SHA-256 "
                                    "differs); resuming would calibrate another packing: start a new run")

    def save_packing(self, packing) -> None:
        """Write the run's compacted packing (atomically) and record its hash in the config."""
        try:
            write_npz(packing, self.packing_file)
        except OSError as exc:
            raise RunDirectoryError(f"cannot write {str(self.packing_file)!r}: {_why(exc)}") from None
        cfg = self.read_config()
        cfg.setdefault("inputs", {})["run_packing_sha256"] = file_sha256(self.packing_file)
        self._write_config(cfg)

    def read_history(self) -> list[Evaluation]:
        """Evaluations recorded so far, in order; a torn last row is dropped from the file (and said)."""
        if not self.history_file.exists():
            return []
        from simulators.errors import SetupError
        from simulators.reading import read_text

        try:  # a regular file of bounded size (a FIFO would block)
            text = read_text(self.history_file, "history")
        except (OSError, UnicodeDecodeError, SetupError) as exc:
            raise RunDirectoryError(f"cannot read history {str(self.history_file)!r}: {exc}") from None
        lines = text.splitlines(keepends=True)
        header = lines[0].rstrip("\r\n").split(",") if lines else list(FILE_COLUMNS)
        # older layouts: no digest (config version 2), and before that no 'engine'
        if header not in (list(FILE_COLUMNS), list(HISTORY_COLUMNS), list(HISTORY_COLUMNS[:-1])):
            raise RunDirectoryError(f"history {str(self.history_file)!r} has header {lines[0].strip()[:80]!r}; "
                                    f"expected {','.join(FILE_COLUMNS)}")
        chained = header[-1] == "digest"
        if self._run_id is None and self.config_file.exists():
            self.read_config()
        if chained and self._run_id is None:
            raise RunDirectoryError(f"history {str(self.history_file)!r} is chained to a run, but "
                                    f"{str(self.config_file)!r} names none: the files come from two runs")
        digest = self._run_id
        rows: list[Evaluation] = []
        for k, line in enumerate(lines[1:], start=2):
            parsed = _parse_row(line, header) if line.endswith("\n") else None
            if parsed is not None:
                ev, text_part, got = parsed
                if chained:
                    want = row_digest(digest, text_part)
                    if got != want:
                        raise RunDirectoryError(
                            f"history {str(self.history_file)!r}: line {k} does not belong to the run in "
                            f"{str(self.config_file)!r} (its digest {got!r} should be {want!r}: the row was "
                            "edited, or the history and the config come from two runs); resuming would mix "
                            "them: start a new run with -o")
                    digest = got
                rows.append(ev)
                continue
            if k < len(lines):
                raise RunDirectoryError(f"history {str(self.history_file)!r}: line {k} is not a row of "
                                        f"{','.join(header)}: {line.strip()[:60]!r}")
            log.warning("%s: the last row (line %d) was cut off mid-write; dropping it, and that "
                        "evaluation is run again", self.history_file, k)
            try:
                atomic_write_text(self.history_file, "".join(lines[:-1]), fsync=True)
            except OSError as exc:
                raise RunDirectoryError(f"cannot write {str(self.history_file)!r}: {_why(exc)}") from None
        self._columns = tuple(header)
        self._last_digest = digest
        return rows

    # ----------------------------------------------------------------- during the run
    def append(self, ev: Evaluation) -> None:
        """Append one evaluation to the history in one write, flushed and fsynced (its digest chained).

        Raises
        ------
        RunDirectoryError
            The row cannot be written (no space, read-only): the rows before it stay, and the run
            resumes from them.
        """
        if self._last_digest is None and (self._run_id is not None or self.history_file.exists()):
            self.read_history()
        values = [_fmt(getattr(ev, k)) for k in self._columns if k != "digest"]
        line = _csv_line(values)
        if self._columns[-1] == "digest":
            self._last_digest = row_digest(self._last_digest, line.rstrip("\n"))
            line = _csv_line(values + [self._last_digest])
        try:
            with open(self.history_file, "a", newline="") as fh:
                fh.write(line)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as exc:
            raise RunDirectoryError(f"cannot append to {str(self.history_file)!r}: {_why(exc)}; the "
                                    f"evaluations before it are kept: free the space and continue with "
                                    f"stiffcal calibrate --resume {self.path}") from None

    def write_result(self, result: dict) -> None:
        """``result.json``, atomically."""
        try:
            atomic_write_text(self.result_file, json.dumps(result, indent=2, default=_json_default))
        except OSError as exc:
            raise RunDirectoryError(f"cannot write {str(self.result_file)!r}: {_why(exc)}; the history is "
                                    f"kept: continue with stiffcal calibrate --resume {self.path}") from None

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


_INT, _STR = ("index", "contacts"), ("engine",)


def _parse_row(line: str, header: list[str]) -> tuple[Evaluation, str, str | None] | None:
    """One history row under ``header``: the evaluation, the row's text without its digest, the digest.

    ``None`` if the line is not a complete row.
    """
    try:
        vals = next(csv.reader([line]))
        if len(vals) != len(header):
            return None
        row = dict(zip(header, vals))
        got = row.pop("digest", None)
        ev = Evaluation(**{k: (int(v) if k in _INT else v if k in _STR else float(v)) for k, v in row.items()})
    except (ValueError, TypeError, StopIteration):
        return None
    text = _csv_line([row[k] for k in header if k != "digest"]).rstrip("\n")
    return ev, text, got




def _fmt(v) -> str:
    return repr(float(v)) if isinstance(v, float) else str(v)  # engine names hold no comma


def _json_default(o):
    try:
        return float(o)
    except (TypeError, ValueError):
        return str(o)
