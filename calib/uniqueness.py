"""Is the answer unique? A scan of E*, nu* over Ks/Kn, and every branch that meets the target.

At a fixed packing E* scales with Kn at fixed Ks/Kn (up to the prestress terms), so the target
E can be met at *every* ratio by choosing Kn, and the question is only where nu*(Ks/Kn) crosses
the target nu. The scan:

1. for each ratio of a log-spaced grid (default 0.01 to 100, :data:`RATIOS`), starts from the
   calibrated Kn moved by the analytical model's E(ratio) and rescales it ``Kn <- Kn E/E*``
   (at most :data:`RESCALES` evaluations) until E* is within :data:`E_TOL` of the target, then
   keeps nu* there. The points are independent jobs (parallel over ``workers``). A point whose
   tests fail, or whose engine fell back (no equilibrium at that stiffness), is kept as such and
   not used;
2. takes every sign change of ``nu* - nu`` between neighbouring usable points as a branch, and
   solves it (:func:`calib.scaled.scaled_solve` on the scan engine, with the scan's own curve as
   the analytical model) from the interpolated crossing to ``tol``;
3. says which branch the calibration returned (nearest in ln Ks/Kn), and which branches are
   **auxetic**: in 2D the slope ratio of Eqs. 26-27, ``n = 1/(1 - nu2^2)``, is blind to the sign of
   the 2D Poisson's ratio, so a specimen that widens under axial compression (lateral ratio < 0)
   shows the target nu without having it. The lateral strain of the constant-stress test keeps
   the sign, and the scan reads it.

The default engine is ``linear``: exact, and cheap next to a dynamic run (some fifty evaluations).
On the 600-disc default case it finds, besides the answer, the branch at Ks/Kn ~ 12 that a
Bayesian peer found and took for a second exact solution: it is auxetic (lateral ratio -0.31).
Two genuine branches (``several_branches``) are picked between with physics the fit does not see
(Hertz-Mindlin contacts give Ks/Kn = 2(1 - nu_s)/(2 - nu_s), 2/3 to 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .ensemble_jobs import PointJob, Pool, evaluate_point
from .problem import make_spec, make_target, make_test_params
from .result import CalibrationResult
from .settings import Settings

#: Default grid: 17 ratios, four per decade from 0.01 to 100.
RATIOS = tuple(float(v) for v in np.logspace(-2, 2, 17))
#: Relative distance of E* from the target under which a scan point counts as on target.
E_TOL = 5e-3
#: Evaluations per scan point (the Kn rescalings).
RESCALES = 3
#: Distance in ln(Ks/Kn) within which a branch is the one the calibration returned.
SAME_BRANCH = 0.1


@dataclass(frozen=True)
class ScanJob:
    """One ratio of the scan (picklable; runs in a worker)."""

    point: PointJob
    ratio: float
    E: float


def scan_point(job: ScanJob, sim=None) -> dict:
    """Rescale Kn at fixed ``job.ratio`` until E* meets ``job.E``; the point's record."""
    from simulators.errors import SimulatorError

    kn, out = job.point.kn, {"ratio": job.ratio, "evaluations": 0}
    for _ in range(RESCALES):
        try:
            ev, codes, lateral = evaluate_point(replace(job.point, kn=kn, ks=kn * job.ratio), sim)
        except SimulatorError as exc:
            return {**out, "kn": kn, "ks": kn * job.ratio, "status": "failed", "error": str(exc)}
        out["evaluations"] += 1
        out.update(kn=ev.kn, ks=ev.ks, E=ev.E, nu=ev.nu, nu_direct=ev.nu_direct, lateral_ratio=lateral)
        if codes:
            return {**out, "status": "fallback", "error": ", ".join(sorted(set(codes)))}
        if abs(ev.E / job.E - 1.0) < E_TOL:
            return {**out, "status": "ok"}
        if not ev.E > 0:
            break
        kn = kn * job.E / ev.E
    return {**out, "status": "off_target", "error": f"E* still {out.get('E', math.nan):.4g} Pa after "
            f"{RESCALES} rescalings"}


@dataclass(frozen=True)
class ScanResult:
    """The scan: its points, the branches that meet the target and which one was returned."""

    engine: str
    target: dict
    points: list
    branches: list
    returned: int | None
    answer: dict
    warnings: list = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"engine": self.engine, "target": self.target, "points": self.points, "branches": self.branches,
                "returned": self.returned, "answer": self.answer, "warnings": self.warnings}


def _model_from(points: list):
    """``(kn, ks) -> (E, nu)`` interpolating the scan (E*/Kn and nu* piecewise linear in ln ratio)."""
    lr = np.array([math.log(p["ratio"]) for p in points])
    g = np.array([p["E"] / p["kn"] for p in points])
    h = np.array([p["nu"] for p in points])

    def model(kn: float, ks: float) -> tuple[float, float]:
        u = math.log(ks / kn)
        return float(kn * np.interp(u, lr, g)), float(np.interp(u, lr, h))

    return model


def scan(s: Settings, answer: dict, packing: str | None, *, engine: str = "linear", options: dict | None = None,
         ratios=RATIOS, workers: int = 1, sim=None, progress=None) -> ScanResult:
    """Scan nu*(Ks/Kn) at E* = E on ``packing`` through ``engine`` and solve every crossing (module doc).

    Parameters
    ----------
    s : Settings
        The run's settings (target, tests, mode, tolerance).
    answer : dict
        ``{"kn", "ks"}`` the calibration returned, N/m.
    packing : str or None
        The run's packing file (``None`` in recompact mode: every evaluation compacts from ``s.seed``).
    engine : str
        The scan's simulator (default ``linear``).
    options : dict, optional
        Its engine options (default: ``s.options`` if ``engine`` is the run's simulator, else none).
    ratios : sequence of float
        Ks/Kn values, sorted.
    workers : int
    sim : Simulator, optional
        An instance to use in this process when its name is ``engine``.
    progress : callable, optional
        ``progress(stage, done, total)``.
    """
    from homog import kinematic
    from simulators.errors import SimulatorError

    from .evaluate import DemEvaluator
    from .scaled import scaled_solve

    target = make_target(s)
    if target.nu is None:
        raise ValueError("an E-only calibration has no nu to scan: every Ks/Kn meets the target")
    ratios = sorted(float(r) for r in ratios)
    opts = dict(s.options if options is None and engine == s.simulator else (options or {}))
    kn0, r0 = float(answer["kn"]), float(answer["ks"]) / float(answer["kn"])

    def shape(r: float) -> float:  # the analytical E per unit Kn: a starting Kn for every ratio
        return float(kinematic.elastic(1.0, r, 0.1, 50.0, s.dim, target.convention)[0])

    base = PointJob(s.as_dict(), packing, engine, opts, kn0, kn0 * r0)
    jobs = [ScanJob(replace(base, kn=kn0 * shape(r0) / shape(r)), r, target.E) for r in ratios]
    pool = Pool(workers, sim)
    try:
        if progress:
            progress("scan: ratios", 0, len(jobs))
        got = pool.map(scan_point, jobs, (lambda k, n: progress("scan: ratios", k, n)) if progress else None)
    finally:
        pool.close()
    points = [g if not isinstance(g, BaseException) else {"ratio": j.ratio, "status": "failed", "error": str(g)}
              for j, g in zip(jobs, got)]
    good = [p for p in points if p["status"] == "ok"]
    flags = []
    bad = [p for p in points if p["status"] != "ok"]
    if bad:
        flags.append({"code": "scan_points_unused", "message": f"{len(bad)} of {len(points)} scan points are not "
                      "used (" + "; ".join(f"Ks/Kn = {p['ratio']:.3g}: {p['status']}" for p in bad[:6])
                      + (" ..." if len(bad) > 6 else "") + ")"})
    from simulators.registry import get_simulator

    eng = sim if sim is not None and sim.name == engine else get_simulator(engine)
    packing_obj = None
    if packing:
        from simulators.io import load_packing

        packing_obj = load_packing(packing)

    ev = DemEvaluator(simulator=eng, target=target, mode=s.mode, test=make_test_params(s).replace(options=opts),
                      packing=packing_obj, spec=make_spec(s, 1.0, 1.0))
    model = _model_from(good) if len(good) >= 2 else None
    branches = []
    for a, b in zip(good, good[1:]):
        da, db = a["nu"] - target.nu, b["nu"] - target.nu
        if da == 0 or da * db > 0:
            continue
        w = da / (da - db)
        u = (1 - w) * math.log(a["ratio"]) + w * math.log(b["ratio"])
        kn = math.exp((1 - w) * math.log(a["kn"]) + w * math.log(b["kn"]))
        gap = sum(1 for p in bad if a["ratio"] < p["ratio"] < b["ratio"])
        try:
            res: CalibrationResult = scaled_solve(ev, (kn, kn * math.exp(u)), target, model, tol=s.tol,
                                                  max_evals=8, ratio_range=(ratios[0] / 2, ratios[-1] * 2))
        except SimulatorError as exc:
            branches.append({"bracket": [a["ratio"], b["ratio"]], "ratio": math.exp(u), "kn": kn,
                             "ks": kn * math.exp(u), "converged": False, "error": str(exc)})
            continue
        h = min(res.history, key=lambda e: e.error)
        branches.append({"bracket": [a["ratio"], b["ratio"]], "ratio": res.x["ks"] / res.x["kn"], "kn": res.x["kn"],
                         "ks": res.x["ks"], "E": h.E, "nu": h.nu, "nu_direct": h.nu_direct, "L": res.fun,
                         "converged": res.success,
                         "lateral_ratio": (1 - w) * a["lateral_ratio"] + w * b["lateral_ratio"],
                         "auxetic": bool((1 - w) * a["lateral_ratio"] + w * b["lateral_ratio"] < 0),
                         "evaluations": res.nfev, "slope_dnu_dlnratio": (db - da) / math.log(b["ratio"] / a["ratio"]),
                         "unused_points_between": gap})
    returned = None
    if branches:
        dist = [abs(math.log(br["ratio"] / r0)) for br in branches]
        k = int(np.argmin(dist))
        returned = k if dist[k] < SAME_BRANCH else None
    met = [i for i, br in enumerate(branches) if br["converged"]]
    real = [i for i in met if not branches[i]["auxetic"]]
    aux = [i for i in met if branches[i]["auxetic"]]

    def name(i: int) -> str:
        br = branches[i]
        return (f"Ks/Kn = {br['ratio']:.4g} (Kn = {br['kn']:.6g}, Ks = {br['ks']:.6g} N/m"
                + (", the one returned" if i == returned else "") + ")")

    if len(real) > 1:
        flags.insert(0, {"code": "several_branches", "message": f"{len(real)} stiffness pairs meet the target on "
                         f"{engine} (E* = E at every Ks/Kn by the choice of Kn, and nu*(Ks/Kn) crosses nu = "
                         f"{target.nu:g} {len(real)} times): " + "; ".join(name(i) for i in real)
                         + ". The calibration cannot tell them apart; choose by physics it does not fit "
                         "(Hertz-Mindlin contacts have Ks/Kn from 2/3 to 1) or by another measured quantity",
                         "count": len(real)})
    if aux:
        flags.insert(len(real) > 1, {
            "code": "auxetic_branch", "message": f"{len(aux)} more stiffness pair(s) meet the error function on "
            f"{engine} but are auxetic: " + "; ".join(name(i) + f" with lateral ratio "
                                                      f"{branches[i]['lateral_ratio']:.3g}" for i in aux)
            + ". The specimen widens under axial compression there; Eqs. 26-27 read nu from the ratio of the two "
            "slopes, which in 2D is blind to the sign of the 2D Poisson's ratio, so such a pair shows the target "
            "nu without having it" + ("" if real else "; no non-auxetic branch was found"), "count": len(aux)})
    if branches and returned is None:
        flags.append({"code": "answer_off_scan", "message": f"the calibration's Ks/Kn = {r0:.4g} is on none of the "
                      f"branches the scan found on {engine} (Ks/Kn = "
                      + ", ".join(f"{br['ratio']:.4g}" for br in branches) + "): the scan engine and the "
                      "calibration's disagree there"})
    if not branches:
        flags.append({"code": "no_branch", "message": f"nu*(Ks/Kn) does not cross nu = {target.nu:g} between "
                      f"Ks/Kn = {ratios[0]:g} and {ratios[-1]:g} on {engine}"})
    tgt = {"E": target.E, "nu": target.nu, "convention": target.convention}
    return ScanResult(engine, tgt, points, branches, returned, {"kn": kn0, "ks": kn0 * r0}, flags)
