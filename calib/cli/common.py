"""Conventions every ``stiffcal`` subcommand keeps.

* ``--json`` prints exactly one JSON object on stdout (progress bars go to stderr).
* A user error prints one clear line on stderr and exits 2; a run failure one line, exit 1.
* Every subcommand's ``--help`` ends with an example.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any, Callable

import numpy as np


def add_json(p: argparse.ArgumentParser) -> None:
    """Add ``--json`` (and ``--quiet``) to a subcommand parser."""
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout instead of text")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def subparser(sub, name: str, help: str, example: str, description: str | None = None) -> argparse.ArgumentParser:
    """Create a subcommand parser whose help ends with ``example``."""
    return sub.add_parser(name, help=help, description=description or help,
                          epilog=f"example:\n  {example}", formatter_class=argparse.RawDescriptionHelpFormatter)


def jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays and non-finite floats to JSON-safe values (NaN -> null)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    return obj


def emit(args: argparse.Namespace, obj: dict, text: str | Callable[[], str]) -> None:
    """Print ``obj`` as JSON if ``--json`` was given, else the human ``text``."""
    if getattr(args, "json", False):
        sys.stdout.write(json.dumps(jsonable(obj), indent=None) + "\n")
    else:
        sys.stdout.write((text() if callable(text) else text).rstrip("\n") + "\n")


class Progress:
    """A :data:`simulators.spec.ProgressFn` drawing one tqdm bar per stage on stderr."""

    def __init__(self, enabled: bool = True, position: int = 0):
        self.enabled = enabled and sys.stderr is not None
        self.position = position
        self._bar = None
        self._stage = None

    def __call__(self, stage: str, done: int, total: int) -> None:
        if not self.enabled:
            return
        from tqdm import tqdm

        if stage != self._stage or self._bar is None:
            self.close()
            self._stage = stage
            self._bar = tqdm(total=total, desc=stage, file=sys.stderr, leave=False,
                             dynamic_ncols=True, mininterval=0.5, position=self.position)
        if total != self._bar.total:
            self._bar.total = total
        self._bar.n = min(done, total)
        self._bar.refresh() if done >= total else self._bar.update(0)
        if done >= total:
            self.close()

    def postfix(self, **kw: Any) -> None:
        """Show ``kw`` beside the current bar."""
        if self._bar is not None:
            self._bar.set_postfix(**kw, refresh=False)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
            self._stage = None


def progress_for(args: argparse.Namespace) -> Progress:
    """The progress reporter a command should use (off with ``--quiet``)."""
    return Progress(enabled=not getattr(args, "quiet", False))


def parse_floats(text: str, name: str, count: tuple[int, ...]) -> list[float]:
    """Parse ``"a,b,c"`` into floats, requiring one of ``count`` items; error names the option."""
    from ..errors import UsageError

    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise UsageError(f"{name} = {text!r} must be comma-separated numbers") from None
    if len(vals) not in count:
        raise UsageError(f"{name} = {text!r} needs {' or '.join(map(str, count))} numbers, got {len(vals)}")
    return vals
