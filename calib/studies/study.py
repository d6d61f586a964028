"""A stiffness study: compact the packings it needs, measure its points, summarise (Figs. 4, 6-8).

The three stiffness studies share one table layout (:data:`COLUMNS`): a point is identified by
the DEM simulator, the dimension, the number of particles, the size distribution, the initial
friction, the seed, the stiffness ratio Ks/Kn and Kn (:data:`KEY`). A study runs in two stages,
each over parallel workers: (1) the packings not yet in the cache are compacted and saved;
(2) the points not yet in the table are measured (:func:`.stiffness.stiffness_point`) and
appended one by one. A point whose packing failed to compact is reported as failed.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from simulators.spec import RadiusSpec

from .packings import compact, pack_job, study_spec
from .runner import run_jobs
from .stiffness import PointJob, stiffness_point
from .table import ResultTable

log = logging.getLogger(__name__)

#: Columns of a stiffness-study table and their types.
COLUMNS = {
    "simulator": "str", "dim": "int", "n": "int", "psd": "str", "friction": "float", "seed": "int",
    "ratio": "float", "kn": "float",
    "porosity": "float", "coordination": "float", "contact_density": "float", "n_contacts": "int",
    "rattlers": "int", "radius": "float", "cu_d60_d10": "float", "cu_d60_d40": "float", "l2_ratio": "float",
    "C_dem": "float", "C_linear": "float", "C_kin_gen": "float", "C_static_gen": "float",
    "C_kin": "float", "C_static": "float", "dem_steps": "int", "seconds": "float",
}
KEY = ("simulator", "dim", "n", "psd", "friction", "seed", "ratio", "kn")
#: The solutions compared with DEM, in plotting order.
SOLUTIONS = ("C_linear", "C_kin_gen", "C_kin", "C_static_gen", "C_static")
LABELS = {"C_dem": "DEM (fixed-lateral slope)", "C_linear": "exact linear engine",
          "C_kin_gen": "generalised kinematic (Eq. 13)", "C_kin": "simplified kinematic (Eq. 21)",
          "C_static_gen": "generalised static", "C_static": "static (Chang 1995)"}


@dataclass(frozen=True)
class Point:
    """What a study asks for at one point.

    Attributes
    ----------
    dim, n : int
        Dimension and number of particles.
    psd : str
        Label of the size distribution (``"mono"`` or ``"table2-3"``...).
    radius : RadiusSpec
        The size distribution.
    closed_radius : float
        Radius of the closed forms (the radius, or d50 / 2), m.
    friction : float
        Initial friction of the compaction.
    seed : int
    ratio : float
        Ks / Kn of the test.
    """

    dim: int
    n: int
    psd: str
    radius: RadiusSpec
    closed_radius: float
    friction: float
    seed: int
    ratio: float


@dataclass(frozen=True)
class Settings:
    """How the points are measured."""

    simulator: str = "numba"
    packer: str = "numba"
    kn: float = 1.0e8
    test_friction: float = 1.0
    damping: float = 0.7
    strain: float = 5.0e-4
    linear: bool = True


@dataclass(frozen=True)
class StudyRun:
    """The outcome of :func:`run_study`: the rows of the requested points and the failures."""

    rows: list
    failures: list = field(default_factory=list)
    computed: int = 0
    reused: int = 0


def ident(p: Point, s: Settings) -> dict:
    """The key columns of point ``p``."""
    return {"simulator": s.simulator, "dim": p.dim, "n": p.n, "psd": p.psd, "friction": float(p.friction),
            "seed": int(p.seed), "ratio": float(p.ratio), "kn": float(s.kn)}


def run_study(name: str, points: list[Point], settings: Settings, out: str | os.PathLike,
              packings: str | os.PathLike | None, workers: int,
              progress: Callable[[str, int, int], None]) -> StudyRun:
    """Run the points of study ``name`` not yet in ``out/<name>.csv``; return every requested row.

    Parameters
    ----------
    name : str
        Study name (the table is ``<name>.csv``).
    points : list of Point
    settings : Settings
    out : path-like
        Output directory.
    packings : path-like or None
        Packing cache folder (default ``out/packings``).
    workers : int
        Worker processes.
    progress : ProgressFn
        ``progress(stage, done, total)``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cache = Path(packings) if packings is not None else out / "packings"
    table = ResultTable(out / f"{name}.csv", COLUMNS, KEY)
    keys = [ident(p, settings) for p in points]
    todo = [(p, k, pack_job(settings.packer, study_spec(p.dim, p.n, p.radius, p.friction, p.seed), cache))
            for p, k in zip(points, keys) if not table.has(k)]
    to_pack = list({j.path: j for _, _, j in todo if not Path(j.path).exists()}.values())
    failures: list[tuple] = []
    stage = f"{name}: compacting packings"
    if to_pack:
        progress(stage, 0, len(to_pack))
        failures += run_jobs(compact, to_pack, workers, lambda j, r, k: progress(stage, k, len(to_pack)))
    point_jobs = [PointJob(ident=tuple(k.items()), packing_path=j.path, simulator=settings.simulator,
                           kn=settings.kn, ks=settings.kn * p.ratio, friction=settings.test_friction,
                           damping=settings.damping, strain=settings.strain, radius=p.closed_radius,
                           linear=settings.linear)
                  for p, k, j in todo if Path(j.path).exists()]  # a failed compaction is in failures
    stage = f"{name}: testing points"
    written = []
    if point_jobs:
        progress(stage, 0, len(point_jobs))

        def keep(job, row, k):
            table.append(row)
            written.append(job)
            progress(stage, k, len(point_jobs))

        failures += run_jobs(stiffness_point, point_jobs, workers, keep)
    rows = table.rows(keys)
    return StudyRun(rows=rows, failures=failures, computed=len(written), reused=len(points) - len(todo))


def ratio_summary(rows: list[dict], group: str = "dim") -> dict:
    """Per ``group`` value: min, mean and max of ``C_x / C_dem`` for every solution, and how many lie above DEM."""
    out: dict = {}
    for g in sorted({r[group] for r in rows}):
        sel = [r for r in rows if r[group] == g and math.isfinite(r["C_dem"]) and r["C_dem"] > 0]
        if not sel:
            continue
        dem = np.array([r["C_dem"] for r in sel])
        entry = {"points": len(sel)}
        for c in SOLUTIONS:
            v = np.array([r[c] for r in sel]) / dem
            v = v[np.isfinite(v)]
            if v.size:
                entry[c] = {"min": float(v.min()), "mean": float(v.mean()), "max": float(v.max()),
                            "above_dem": int(np.sum(v > 1.0)), "of": int(v.size)}
        out[str(g)] = entry
    return out


def relative_error(row: dict, column: str) -> float:
    """``(C_column - C_dem) / C_dem`` of one row (positive: the solution overpredicts DEM)."""
    return (row[column] - row["C_dem"]) / row["C_dem"]
