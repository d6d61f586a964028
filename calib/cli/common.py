"""Conventions every ``stiffcal`` subcommand keeps.

* ``--json`` prints exactly one JSON object on stdout.
* Progress bars go to stderr, and only to a terminal: never with ``--json`` or when stderr is
  a file or a pipe, unless ``--progress`` forces them (``--no-progress`` / ``--quiet`` turn them
  off). A bar shows what is converging (:mod:`simulators.progress`), not a step budget.
* A user error prints one clear line on stderr and exits 2; a run failure one line, exit 1.
* Every subcommand's ``--help`` ends with an example.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any, Callable, Mapping

import numpy as np


def add_json(p: argparse.ArgumentParser, progress: bool = True) -> None:
    """Add ``--json`` and, for a command that draws bars, ``--progress / --no-progress / --quiet``."""
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout instead of text")
    if not progress:
        return
    g = p.add_mutually_exclusive_group()
    g.add_argument("--progress", dest="progress", action="store_true", default=None,
                   help="draw progress bars on stderr even when it is not a terminal or with --json")
    g.add_argument("--no-progress", dest="progress", action="store_false",
                   help="no progress bars (default off a terminal and with --json)")
    p.add_argument("--quiet", action="store_true", help="same as --no-progress")
    p.set_defaults(progress=None)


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


#: Short names of the quantities engines report in ``info`` (:mod:`simulators.progress`).
_LABELS = {"wall_stress_error": "stress err", "unbalanced": "unbalanced"}


def describe_info(info: Mapping[str, float]) -> str:
    """``info`` as a short postfix: ``stress err 3.2e-03 (tol 1e-02), strain 0.0002 → 0.0005``."""
    parts = []
    for k, v in info.items():
        if k.endswith("_tolerance") and k[: -len("_tolerance")] in info:
            continue
        if k.startswith("target_") and k[len("target_"):] in info:
            continue
        label = _LABELS.get(k, k.replace("_", " "))
        if f"{k}_tolerance" in info:
            text = f"{label} {v:.1e} (tol {info[k + '_tolerance']:.0e})"
        else:
            text = f"{label} {v:.3g}"
        if f"target_{k}" in info:
            text += f" → {info['target_' + k]:.3g}"
        parts.append(text)
    return ", ".join(parts)


def stiffness_notes(kn: float, ks: float, dim: int) -> list[str]:
    """What a stiffness pair implies that a user may not expect (refused by nothing)."""
    if ks > kn:
        nu = "(Kn - Ks)/(4Kn + Ks)" if dim == 3 else "(Kn - Ks)/(3Kn + Ks) (intrinsic)"
        return [f"Ks/Kn = {ks / kn:.3g} > 1: the kinematic solution then has lambda proportional to "
                f"Kn - Ks < 0 and nu = {nu} < 0 (an auxetic solid, Eqs. 21-23 derived); a DEM specimen "
                "with Ks > Kn is legal, but expect a small or negative Poisson's ratio"]
    return []


def add_notes(args: argparse.Namespace, obj: dict, kn: float, ks: float, dim: int) -> None:
    """Put :func:`stiffness_notes` in ``obj["notes"]`` and, for a person, on stderr."""
    notes = stiffness_notes(kn, ks, dim)
    if notes:
        obj["notes"] = notes
        if not getattr(args, "json", False):
            for n in notes:
                print(f"note: {n}", file=sys.stderr)


def stderr_is_terminal() -> bool:
    """Whether stderr is an interactive terminal (where bars belong)."""
    try:
        return sys.stderr is not None and sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


class Progress:
    """A :data:`simulators.spec.ProgressFn` drawing one tqdm bar per stage on stderr.

    Parameters
    ----------
    enabled : bool
        Whether bars are wanted at all.
    position : int
        tqdm line (0 outer, 1 inner).
    force : bool
        Draw even when stderr is not a terminal (``--progress``); otherwise bars are drawn only
        on a terminal.

    A stage reported with ``info`` (what is converging) shows a percentage and the named
    quantities; one without shows ``done/total`` (jobs, evaluations).
    """

    def __init__(self, enabled: bool = True, position: int = 0, force: bool = False):
        self.enabled = bool(enabled) and sys.stderr is not None and (force or stderr_is_terminal())
        self.position = position
        self._bar = None
        self._stage = None

    def __call__(self, stage: str, done: int, total: int, info: Mapping[str, float] | None = None) -> None:
        if not self.enabled:
            return
        from tqdm import tqdm

        if stage != self._stage or self._bar is None:
            self.close()
            self._stage = stage
            fmt = ("{desc}: {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}{postfix}]" if info is not None
                   else None)
            self._bar = tqdm(total=total, desc=stage, file=sys.stderr, leave=False, bar_format=fmt,
                             dynamic_ncols=True, mininterval=0.5, position=self.position)
        if total != self._bar.total:
            self._bar.total = total
        if info is not None:
            self._bar.set_postfix_str(describe_info(info), refresh=False)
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


def progress_for(args: argparse.Namespace, position: int = 0) -> Progress:
    """The progress reporter a command should use.

    Bars are drawn on a terminal unless ``--json``; ``--progress`` forces them anywhere,
    ``--no-progress`` or ``--quiet`` turns them off.
    """
    flag = getattr(args, "progress", None)
    if getattr(args, "quiet", False) or flag is False:
        return Progress(enabled=False, position=position)
    if flag:
        return Progress(enabled=True, position=position, force=True)
    return Progress(enabled=not getattr(args, "json", False), position=position)


def parse_floats(text: str, name: str, count: tuple[int, ...]) -> list[float]:
    """Parse ``"a,b,c"`` into finite floats, requiring one of ``count`` items; errors name the option."""
    from ..errors import UsageError

    try:
        vals = [float(v) for v in str(text).split(",")]
    except ValueError:
        raise UsageError(f"{name} = {text!r} must be comma-separated numbers") from None
    if len(vals) not in count:
        raise UsageError(f"{name} = {text!r} needs {' or '.join(map(str, count))} numbers, got {len(vals)}")
    if not all(math.isfinite(v) for v in vals):
        raise UsageError(f"{name} = {text!r}: every number must be finite (no nan or inf)")
    return vals
