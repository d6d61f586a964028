"""The hybrid calibration of Section 4.3.3 (Fig. 11): first guess, then DEM evaluations.

:func:`run_calibration` ties the pieces together: settings -> target -> packing (``retest``)
or packing specification (``recompact``) -> first guess (Eqs. 29-30 derived, contact density
from the fit of Fig. 10, an explicit packing parameter, or the actual packing) -> the chosen
method (:mod:`calib.descent` or :mod:`calib.scaled`) through a :class:`DemEvaluator` whose every
evaluation is appended to the run directory's history as soon as it is known.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from simulators.contacts import packing_stats
from simulators.errors import SimulatorError
from simulators.interface import Simulator
from simulators.packing import Material, Packing, load_packing
from simulators.spec import PackingSpec, ProgressFn, RadiusSpec, TestParams

from .descent import paper_descent
from .evaluate import DemEvaluator
from .guess import contact_density_from_parameter, first_guess, packing_parameter
from .problem import Target
from .result import CalibrationResult, Evaluation
from .rundir import RunDirectory
from .scaled import scaled_solve
from .settings import Settings

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Prepared:
    """What a run needs before its first evaluation."""

    target: Target
    spec: PackingSpec
    test: TestParams
    packing: Packing | None
    guess: dict


def make_target(s: Settings) -> Target:
    return Target(E=s.E, nu=s.nu, dim=s.dim, convention=s.convention, beta1=s.beta1, beta2=s.beta2)


def make_spec(s: Settings, kn: float, ks: float) -> PackingSpec:
    radius = (RadiusSpec("mono", s.radius) if s.rmax is None else RadiusSpec("uniform", s.radius, s.rmax))
    return PackingSpec(dim=s.dim, n=s.n, radius=radius, stress=s.stress, seed=s.seed,
                       material=Material(kn=kn, ks=ks, friction=s.initial_friction, damping=s.damping),
                       options=dict(s.options))


def _guess_radius(s: Settings, packing: Packing | None) -> float:
    if packing is not None:
        import numpy as np

        return float(np.median(packing.radii))
    return s.radius if s.rmax is None else 0.5 * (s.radius + s.rmax)


def prepare(s: Settings, sim: Simulator, rundir: RunDirectory | None, progress: ProgressFn | None) -> Prepared:
    """Target, packing and first guess of a run (compacting the packing if needed)."""
    target = make_target(s)
    sim.check_dim(s.dim)
    test = TestParams(kn=1.0, ks=1.0, friction=s.friction, strain=s.strain, damping=s.damping,
                      stress=s.stress, options=dict(s.options))
    packing = None
    if s.packing:
        packing = load_packing(s.packing)
        if packing.dim != s.dim:
            raise SimulatorError(f"packing {s.packing!r} is {packing.dim}D but dim = {s.dim}")
    elif rundir is not None and rundir.packing_file.exists():
        packing = load_packing(rundir.packing_file)

    def guess_from_parameter(P: float, how: str) -> dict:
        r = _guess_radius(s, packing)
        return first_guess(target, r, contact_density_from_parameter(P, r, s.dim),
                           convention=s.guess_convention, nu_for_guess=s.nu_for_guess, estimate=how)

    # a guess that needs no packing: from an explicit packing parameter or the Fig. 10 fit
    pre = None
    if s.estimate == "parameter":
        pre = guess_from_parameter(s.packing_parameter, f"packing parameter {s.packing_parameter:g}")
    else:
        try:
            P = packing_parameter(s.initial_friction, s.dim)
            pre = guess_from_parameter(P, f"Fig. 10 fit at initial friction {s.initial_friction:g}: P = {P:.4g}")
        except Exception as exc:  # no fit shipped for this dim: fall back below
            log.info("no packing fit: %s", exc)
            if s.estimate == "fit":
                raise
    if packing is None and (s.mode == "retest" or s.estimate == "packing"):
        kn_c, ks_c = (pre["kn"], pre["ks"]) if pre else (1e8, 5e7)
        if not sim.can_pack:
            raise SimulatorError(f"simulator {sim.name!r} cannot make packings; give a packing file")
        packing = sim.make_packing(make_spec(s, kn_c, ks_c), progress)
        if rundir is not None:
            packing.save(rundir.packing_file)
    if s.estimate == "packing":
        st = packing_stats(packing)
        guess = first_guess(target, _guess_radius(s, packing), st.contact_density, convention=s.guess_convention,
                            nu_for_guess=s.nu_for_guess,
                            estimate=f"actual packing: Nc = {st.n_contacts}, volume = {st.volume:.6g}, "
                                     f"porosity = {st.porosity:.4f}"
                                     + (" (Eq. 32: 1 - particle volume / box volume, negative when "
                                        "the overlaps are large)" if st.porosity < 0 else ""))
    else:
        guess = pre
    spec = make_spec(s, guess["kn"], guess["ks"])
    return Prepared(target=target, spec=spec, test=test, packing=packing if s.mode == "retest" else None,
                    guess=guess)


def run_calibration(s: Settings, sim: Simulator, rundir: RunDirectory | None = None,
                    progress: ProgressFn | None = None, on_evaluation=None):
    """Calibrate per ``s`` through ``sim``; resumes from ``rundir``'s history if it has one.

    Returns
    -------
    result : CalibrationResult
    last : ElasticResult or None
        The tests of the last evaluation run in this process (None if all were resumed).

    Parameters
    ----------
    on_evaluation : callable or None
        ``(Evaluation, ElasticResult or None, cached: bool)`` after each evaluation.
    """
    if rundir is not None and not rundir.config_file.exists():
        rundir.create({"settings": s.as_dict()})
    prep = prepare(s, sim, rundir, progress)
    cache = {}
    if rundir is not None:
        cache = {(h.kn, h.ks): h for h in rundir.read_history()}

    hist: list[Evaluation] = []

    def record(ev: Evaluation, res, cached: bool) -> None:
        hist.append(ev)
        if rundir is not None and not cached:
            rundir.append(ev)
        if on_evaluation:
            on_evaluation(ev, res, cached)

    ev = DemEvaluator(simulator=sim, target=prep.target, mode=s.mode, test=prep.test, packing=prep.packing,
                      spec=prep.spec, progress=progress, cache=cache, on_result=record)
    k0 = (prep.guess["kn"], prep.guess["ks"])
    try:
        if s.method == "paper":
            res = paper_descent(ev, k0, alpha=(s.alpha_n, s.alpha_s), eta=(s.eta_n, s.eta_s), tol=s.tol,
                                max_evals=s.max_evals)
        else:
            model = _kinematic_model(s, prep)
            res = scaled_solve(ev, k0, prep.target, model, tol=s.tol, max_evals=s.max_evals)
    except KeyboardInterrupt:
        from .result import finish

        if not hist:
            raise
        res = finish(hist, 3, len(hist) - 1, "interrupted; continue with --resume", s.method)
    from dataclasses import replace

    return replace(res, mode=s.mode, initial=prep.guess), ev.last


def _kinematic_model(s: Settings, prep: Prepared):
    from homog import kinematic

    r, cd = prep.guess["radius"], prep.guess["contact_density"]
    conv = prep.target.convention

    def model(kn: float, ks: float):
        E, nu = kinematic.elastic(kn, ks, r, cd, s.dim, conv)
        return float(E), float(nu)

    return model
