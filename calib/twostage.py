"""Two-stage calibration: the exact linear engine as a surrogate, the dynamic engine as the judge.

A dynamic evaluation (numba, pymunk, LAMMPS) costs seconds to hours; the ``linear`` engine's
exact small-strain response of the same packing costs a fraction of a second and differs from
the dynamic one by about 1-2% in E and nu (sliding contacts, the path of the re-equilibration;
``docs/linear.md``). So (output space mapping):

1. calibrate on the surrogate to ``tol / 10`` (:data:`SURROGATE_TOL_FACTOR`) from the first guess;
2. evaluate the judge at the surrogate's answer ``k``; done if its ``L < tol``;
3. otherwise model the judge as the surrogate corrected at ``k``,
   ``E_judge(k') ~ a E_sur(k')`` and ``nu_judge(k') ~ nu_sur(k') + b`` with
   ``a = E_judge(k) / E_sur(k)``, ``b = nu_judge(k) - nu_sur(k)``, calibrate the surrogate to the
   shifted target ``(E / a, nu - b)`` from ``k``, and go to 2 with the new answer; ``a`` and
   ``b`` are measured again at every judge evaluation.

The judge alone decides convergence and counts against ``max_evals``; the surrogate's
evaluations are recorded too (their ``engine`` column says which), and both are read back on
resume. Where the surrogate cannot serve (it fails on the packing, or cannot reach a shifted
target), the run falls back to the direct method on the judge from the best point so far, and
says so in the result's warnings.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Callable

from simulators.errors import SimulatorError

from .errors import CalibError
from .problem import Target
from .result import CalibrationResult, Evaluation, Status, finish

log = logging.getLogger(__name__)

#: The surrogate stage solves to this fraction of the tolerance.
SURROGATE_TOL_FACTOR = 0.1

#: Surrogate evaluations allowed per stage.
SURROGATE_MAX_EVALS = 30

#: Degrees of freedom (particles x (dim + rotations)) above which the ``linear`` surrogate skips
#: its Newton re-equilibration at each new Kn and answers to first order from the packing's own
#: forces (the judge's correction absorbs the difference). Measured (Intel Xeon, 2 cores):
#: 600 discs (1800 DOFs) re-equilibrate in 0.25 s an evaluation and then need one judge
#: evaluation; 4369 spheres (26 214 DOFs) take 10-45 s an evaluation to re-equilibrate against
#: 2.2 s to first order, for two judge evaluations either way.
FIRST_ORDER_ABOVE_DOFS = 10_000


def surrogate_options(name: str, packing) -> dict:
    """Engine options the surrogate called ``name`` runs with on ``packing`` (the judge's options
    are the judge's alone)."""
    if name != "linear":
        return {}
    dofs = packing.n * (packing.dim + (1 if packing.dim == 2 else 3))
    return {"reequilibrate": False} if dofs > FIRST_ORDER_ABOVE_DOFS else {}


def retarget(ev: Evaluation, target: Target) -> Evaluation:
    """``ev`` with its errors recomputed against ``target`` (its E*, nu* unchanged)."""
    eE, enu, L = target.errors(ev.E, ev.nu)
    return dataclasses.replace(ev, E_error=eE, nu_error=enu, error=L)


def judge_jacobian(jacobian: dict, target: Target) -> dict:
    """The surrogate's final Jacobian as the judge's: ``E_judge = a E_sur`` and ``nu_judge = nu_sur + b``
    leave ``d(ln E, nu)/d(ln Kn, ln Ks/Kn)`` unchanged (the record is free of the target's nu)."""
    if not jacobian:
        return {}
    return {**jacobian, "source": f"two-stage: the surrogate's final Jacobian ({jacobian.get('source', '')}); "
                                  "the judge is modelled as a E_sur, nu_sur + b",
            "target": {"E": float(target.E), "nu": None if target.nu is None else float(target.nu)}}


def two_stage(judge: Callable[[float, float], Evaluation], surrogate: Callable[[float, float], Evaluation],
              k0: tuple[float, float], settings, prep, method) -> CalibrationResult:
    """Calibrate through ``judge`` with ``surrogate`` doing the search (module docstring).

    Parameters
    ----------
    judge, surrogate : callable
        ``(kn, ks) -> Evaluation`` of the dynamic engine and of the surrogate engine, both
        against ``prep.target``.
    k0 : (float, float)
        First guess, N/m.
    settings : Settings
        ``tol`` and ``max_evals`` (judge evaluations) are read.
    prep : calib.problem.Prepared
        Its ``target`` is the real one.
    method : Method
        The inner method (:data:`calib.methods.METHODS`) that searches on the surrogate, and that
        the fallback runs on the judge.
    """
    target: Target = prep.target
    inner = settings.replace(tol=settings.tol * SURROGATE_TOL_FACTOR, max_evals=SURROGATE_MAX_EVALS)
    judged: list[Evaluation] = []
    stages: list[dict] = []
    a, b = 1.0, 0.0
    k = k0
    nsur = 0

    def fallback(why: str) -> CalibrationResult:
        log.warning("two-stage calibration: %s; continuing with the %s method on %s alone", why,
                    settings.method, judged[-1].engine if judged else "the dynamic engine")
        start = (min(judged, key=lambda h: h.error) if judged else None)
        kk = (start.kn, start.ks) if start else k0
        left = settings.max_evals - len(judged)
        if left < 1:
            res = finish(judged, Status.BUDGET_SPENT, len(judged), f"evaluation budget of "
                         f"{settings.max_evals} spent without L < {settings.tol:g}", settings.method)
        else:
            direct = method.run(judge, kk, settings.replace(max_evals=left), prep)
            res = finish(judged + list(direct.history), direct.status, len(judged) + direct.nit,
                         direct.message, settings.method, jacobian=direct.jacobian)
        info = {"fallback": why, "stages": stages, "evaluations": nsur}
        return dataclasses.replace(res, surrogate=info)

    while True:
        try:
            shifted = Target(E=target.E / a, nu=None if target.nu is None else target.nu - b, dim=target.dim,
                             convention=target.convention, beta1=target.beta1, beta2=target.beta2)
        except CalibError as exc:
            return fallback(f"the corrected surrogate target is out of reach ({exc})")
        try:
            res_s = method.run(lambda kn, ks: retarget(surrogate(kn, ks), shifted), k, inner,
                               dataclasses.replace(prep, target=shifted))
        except SimulatorError as exc:
            return fallback(f"the surrogate failed on this packing ({exc})")
        nsur += res_s.nfev
        if not res_s.success:
            return fallback(f"the surrogate did not reach E = {shifted.E:.6g} Pa"
                            + (f", nu = {shifted.nu:.4g}" if shifted.nu is not None else "")
                            + f" ({res_s.message})")
        k = (res_s.x["kn"], res_s.x["ks"])
        at = res_s.history[-1]
        ev = judge(*k)
        judged.append(ev)
        stages.append({"kn": k[0], "ks": k[1], "surrogate_E": at.E, "surrogate_nu": at.nu,
                       "E_factor": a, "nu_shift": b, "surrogate_evaluations": res_s.nfev,
                       "judge_L": ev.error})
        info = {"stages": stages, "evaluations": nsur}
        jac = judge_jacobian(res_s.jacobian, target)
        if ev.error < settings.tol:
            res = finish(judged, Status.CONVERGED, len(judged),
                         f"converged: L = {ev.error:.3g} < {settings.tol:g} after {len(judged)} dynamic "
                         f"evaluation(s) and {nsur} surrogate ones", settings.method)
            return dataclasses.replace(res, surrogate=info, jacobian=jac)
        if not (math.isfinite(ev.E) and ev.E > 0 and math.isfinite(ev.nu)):
            return dataclasses.replace(finish(judged, Status.NO_PROGRESS, len(judged),
                                              "the dynamic tests failed at the surrogate's answer",
                                              settings.method), surrogate=info, jacobian=jac)
        if len(judged) >= settings.max_evals:
            return dataclasses.replace(finish(judged, Status.BUDGET_SPENT, len(judged),
                                              f"evaluation budget of {settings.max_evals} spent without "
                                              f"L < {settings.tol:g}", settings.method), surrogate=info,
                                       jacobian=jac)
        a = ev.E / at.E
        b = ev.nu - at.nu
