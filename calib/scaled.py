"""A calibration method that uses the scaling of the linear contact model (beyond the paper).

At a fixed packing the linear contact model has no length or force scale of its own besides the
stiffnesses, so (up to the prestress terms, of order confining stress / modulus)

    E*(Kn, Ks) = Kn g(Ks/Kn),        nu*(Kn, Ks) = h(Ks/Kn).

The method therefore iterates on ``u = ln(Ks/Kn)`` and the stiffness scale separately:

* ``u``: a secant step on ``nu*(u)`` through the last two evaluations; with only one (or a
  degenerate secant) the slope of the analytical model ``dnu/du`` is used instead;
* ``Kn``: the measured ``E*/(Kn g_model(u))`` is taken as a correction factor ``c`` of the
  analytical model, and ``Kn = E / (c g_model(u_next))``. With ``u`` unchanged this is the exact
  rescaling ``Kn := Kn E / E*``.

With E alone (``beta2 = 0``) ``u`` stays at its first-guess value and only the scale moves.
"""

from __future__ import annotations

import math
from typing import Callable

from .problem import Target
from .result import CalibrationResult, Evaluation, finish

U_MIN, U_MAX = math.log(1e-3), math.log(10.0)
MAX_DU = 1.5


def scaled_solve(evaluate: Callable[[float, float], Evaluation], k0: tuple[float, float], target: Target,
                 model: Callable[[float, float], tuple[float, float]], *, tol: float = 1e-4,
                 max_evals: int = 8, callback: Callable[[Evaluation], None] | None = None) -> CalibrationResult:
    """Calibrate ``(Kn, Ks)`` from ``k0`` using the scaling of the linear contact model.

    Parameters
    ----------
    evaluate : callable
        ``(kn, ks) -> Evaluation``.
    k0 : (float, float)
        First guess, N/m.
    target : Target
    model : callable
        ``(kn, ks) -> (E, nu)`` analytical model in the target's convention (its shape in
        ``Ks/Kn`` guides the steps; its level is corrected by the measurements).
    tol : float
        Stop when ``L < tol``.
    max_evals : int
        Budget of evaluations (the first guess included).
    """
    hist: list[Evaluation] = []

    def run(kn: float, ks: float) -> Evaluation:
        ev = evaluate(kn, ks)
        hist.append(ev)
        if callback:
            callback(ev)
        return ev

    def g_model(u: float) -> float:
        return model(1.0, math.exp(u))[0]

    def nu_slope_model(u: float) -> float:
        h = 1e-4
        return (model(1.0, math.exp(u + h))[1] - model(1.0, math.exp(u - h))[1]) / (2 * h)

    kn, ks = k0
    cur = run(kn, ks)
    nit = 0
    pinned = 0
    while cur.error >= tol:
        if not math.isfinite(cur.error):
            return finish(hist, 2, nit, "the tests failed at this point (non-finite E* or nu*)", "scaled")
        if len(hist) >= max_evals:
            return finish(hist, 1, nit, f"evaluation budget of {max_evals} spent without L < {tol:g}", "scaled")
        u = math.log(cur.ks / cur.kn)
        u_next = u
        if target.uses_nu:
            slope = None
            prev = next((h for h in reversed(hist[:-1])
                         if abs(math.log(h.ks / h.kn) - u) > 1e-9 and math.isfinite(h.nu)), None)
            ms = nu_slope_model(u)
            if prev is not None:
                s = (cur.nu - prev.nu) / (u - math.log(prev.ks / prev.kn))
                if s != 0.0 and math.copysign(1.0, s) == math.copysign(1.0, ms):
                    slope = s
            if slope is None:
                slope = ms
            du = (target.nu - cur.nu) / slope if slope != 0.0 else 0.0
            du = max(-MAX_DU, min(MAX_DU, du))
            u_next = max(U_MIN, min(U_MAX, u + du))
            if u_next in (U_MIN, U_MAX) and u in (U_MIN, U_MAX):
                pinned += 1
                if pinned >= 2:
                    return finish(hist, 2, nit, f"target nu = {target.nu:g} is out of reach: Ks/Kn pinned at "
                                              f"{math.exp(u_next):.3g} with nu* = {cur.nu:.4g}", "scaled")
        c = cur.E / (cur.kn * g_model(u))
        kn = target.E / (c * g_model(u_next))
        ks = kn * math.exp(u_next)
        cur = run(kn, ks)
        nit += 1
    return finish(hist, 0, nit, f"converged: L = {cur.error:.3g} < {tol:g}", "scaled")

