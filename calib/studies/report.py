"""Plain-text tables of the studies (what ``stiffcal study ...`` prints without ``--json``)."""

from __future__ import annotations

import math
from typing import Sequence

from .study import SOLUTIONS

SHORT = {"C_dem": "DEM", "C_linear": "linear", "C_kin_gen": "kin-gen", "C_kin": "kin",
         "C_static_gen": "stat-gen", "C_static": "static"}


def _f(v: float, w: int, p: int) -> str:
    return f"{'nan':>{w}}" if not math.isfinite(v) else f"{v:>{w}.{p}f}"


def stiffness_table(rows: Sequence[dict], lead: Sequence[tuple[str, str, int, int]]) -> str:
    """One line per row: the ``lead`` columns ``(key, header, width, decimals)`` then C of every solution, MPa."""
    cols = ("C_dem",) + SOLUTIONS
    head = " ".join(f"{h:>{w}}" for _, h, w, _ in lead) + " " + " ".join(f"{SHORT[c]:>9}" for c in cols)
    lines = [head + "   (C in MPa)"]
    for r in rows:
        left = " ".join(_f(float(r[k]), w, p) if not isinstance(r[k], str) else f"{r[k]:>{w}}"
                        for k, _, w, p in lead)
        lines.append(left + " " + " ".join(_f(r[c] / 1e6, 9, 2) for c in cols))
    return "\n".join(lines)


def ratio_lines(summary: dict) -> list[str]:
    """``2D: kin-gen/DEM 1.41..1.62 (mean 1.50, 5/5 above DEM); ...`` per dimension."""
    out = []
    for d, entry in summary.items():
        parts = []
        for c in SOLUTIONS:
            s = entry.get(c)
            if s:
                parts.append(f"{SHORT[c]}/DEM {s['min']:.3f}..{s['max']:.3f} (mean {s['mean']:.3f}, "
                             f"{s['above_dem']}/{s['of']} above DEM)")
        out.append(f"{d}D: " + "; ".join(parts))
    return out
