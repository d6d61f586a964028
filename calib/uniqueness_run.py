"""The uniqueness scan of a finished run directory: ``DIR/scan.json``, ``DIR/scan.png``, and the
result's warnings (``stiffcal scan DIR``, ``stiffcal calibrate --scan``)."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from simulators.atomic import atomic_write_text

from .errors import RunDirectoryError
from .rundir import RunDirectory
from .records import checked_result, read_json_object, stored_settings
from .uniqueness import RATIOS, ScanResult, scan

#: Warning codes a scan puts on a result (replaced when the run is scanned again).
SCAN_CODES = ("several_branches", "auxetic_branch", "answer_off_scan", "no_branch", "scan_points_unused")


def scan_run_directory(path: str | os.PathLike, *, engine: str = "linear", ratios=RATIOS, workers: int = 1,
                       progress=None, rundir: RunDirectory | None = None) -> tuple[ScanResult, dict]:
    """Scan the finished run in ``path`` around its answer; write its files; return the scan and files.

    The scan uses the run's packing (``packing.npz`` or the ``--packing`` file; a ``recompact``
    run compacts from its seed at each evaluation) and test settings. ``result.json`` gets the
    scan's warnings (atomically).

    ``rundir`` is the run's :class:`RunDirectory` when the caller holds its lock already
    (``stiffcal calibrate --scan``); otherwise the scan takes the lock while it writes.

    Raises
    ------
    RunDirectoryError
        ``path`` holds no finished calibration (no ``result.json``), its ``result.json`` /
        ``config.json`` is not what stiffcal writes (:mod:`calib.records`), or another process
        writes it.
    """
    rd = rundir if rundir is not None else RunDirectory(path)
    mine = rundir is None
    if not rd.path.is_dir():
        raise RunDirectoryError(f"run directory {str(rd.path)!r} does not exist")
    cfg = rd.read_config()
    if not rd.result_file.exists():
        raise RunDirectoryError(f"{str(rd.path)!r} holds no finished calibration (no result.json); "
                                "finish it with stiffcal calibrate --resume first")
    rd.lock()  # scan.json, scan.png and result.json are rewritten: no calibration may be writing them
    try:
        return _scan_locked(rd, cfg, engine, ratios, workers, progress)
    finally:
        if mine:
            rd.release()


def _scan_locked(rd: RunDirectory, cfg: dict, engine, ratios, workers, progress) -> tuple[ScanResult, dict]:
    result = checked_result(read_json_object(rd.result_file, "result file"), str(rd.result_file))
    s = stored_settings(cfg, str(rd.config_file))
    packing = (str(rd.packing_file) if rd.packing_file.exists() else s.packing) if s.mode == "retest" else None
    sr = scan(s, result["x"], packing, engine=engine, ratios=ratios, workers=workers, progress=progress)
    files = {"scan": str(rd.path / "scan.json"), "figure": str(rd.path / "scan.png")}
    atomic_write_text(rd.path / "scan.json", json.dumps(_clean(sr.as_dict()), indent=2))
    plot_scan(sr, rd.path / "scan.png")
    result["warnings"] = [w for w in result.get("warnings", [])
                          if not (isinstance(w, dict) and w.get("code") in SCAN_CODES)] + sr.warnings
    result["scan"] = {"engine": sr.engine, "branches": len([b for b in sr.branches if b.get("converged")]),
                      "auxetic": len([b for b in sr.branches if b.get("converged") and b.get("auxetic")]),
                      "returned": sr.returned, "file": files["scan"]}
    rd.write_result(result)
    return sr, files


def _clean(o):
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def plot_scan(sr: ScanResult, path: str | os.PathLike) -> Path:
    """nu* against Ks/Kn at E* = E (log x) with the target, the branches and the returned answer;
    Kn against Ks/Kn beside it."""
    from .figures import pyplot, save_figure

    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    ok = [p for p in sr.points if p["status"] == "ok"]
    other = [p for p in sr.points if p["status"] != "ok" and "nu" in p]
    nu_t = sr.target["nu"]
    a.axhline(nu_t, color="k", lw=0.8, label=f"target nu = {nu_t:g}")
    a.semilogx([p["ratio"] for p in ok], [p["nu"] for p in ok], "o-", color="C0", ms=4,
               label=f"nu* at E* = E ({sr.engine})")
    if other:
        a.semilogx([p["ratio"] for p in other], [p["nu"] for p in other], "x", color="0.5",
                   label="not used (fallback, off target)")
    lat = [p for p in ok if p.get("lateral_ratio") is not None]
    if lat:
        a.axhline(0.0, color="0.6", lw=0.6)
        a.semilogx([p["ratio"] for p in lat], [p["lateral_ratio"] for p in lat], "--", color="0.45", lw=1,
                   label="lateral ratio -eps_lat/eps_ax (keeps the sign)")
    for i, br in enumerate(sr.branches):
        if not br.get("converged"):
            continue
        mk, col = ("*", "C3") if i == sr.returned else (("v", "C4") if br.get("auxetic") else ("D", "C2"))
        lab = "branch returned" if i == sr.returned else ("auxetic branch (lateral ratio < 0)" if br.get("auxetic")
                                                           else "other branch")
        a.semilogx([br["ratio"]], [br["nu"]], mk, color=col, ms=11 if mk == "*" else 7,
                   label=f"{lab}: Ks/Kn = {br['ratio']:.3g}")
        b.loglog([br["ratio"]], [br["kn"]], mk, color=col, ms=11 if mk == "*" else 7)
    r0 = sr.answer["ks"] / sr.answer["kn"]
    a.axvline(r0, color="C3", ls=":", lw=1, label=f"calibrated Ks/Kn = {r0:.3g}")
    a.set_xlabel("Ks / Kn")
    a.set_ylabel(f"nu* ({sr.target['convention']})")
    a.set_title("Poisson's ratio where E* meets the target", fontsize=9)
    a.legend(fontsize=7)
    b.loglog([p["ratio"] for p in ok], [p["kn"] for p in ok], "o-", color="C0", ms=4)
    b.set_xlabel("Ks / Kn")
    b.set_ylabel("Kn that gives E* = E (N/m)")
    b.set_title(f"E = {sr.target['E']:.3g} Pa", fontsize=9)
    for ax in (a, b):
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)
