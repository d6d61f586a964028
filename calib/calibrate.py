"""The hybrid calibration of Section 4.3.3 (Fig. 11): first guess, then DEM evaluations.

:func:`run_calibration` ties the pieces together: settings -> target -> packing (``retest``)
or packing specification (``recompact``) -> first guess (Eqs. 29-30 derived, contact density
from the fit of Fig. 10, an explicit packing parameter, or the actual packing) -> the chosen
method (:data:`calib.methods.METHODS`) through a :class:`DemEvaluator` whose every evaluation is
appended to the run directory's history as soon as it is known. Every input is checked before
the run directory is created (:func:`check_settings`), and the directory is created in one place
(:func:`open_run`).
"""

from __future__ import annotations

import logging
import os
from dataclasses import replace

from simulators.contacts import packing_stats
from simulators.diagnostics import FALLBACKS, fallback_warnings
from simulators.errors import RunError, SimulatorError
from simulators.interface import Simulator
from simulators.measure import ELASTIC
from simulators.io import load_packing as read_packing
from simulators.packing import Packing
from simulators.spec import ProgressFn

from .diagnostics import calibration_warnings, target_warnings
from .errors import CalibError, RunDirectoryError
from .evaluate import DemEvaluator
from .guess import contact_density_from_parameter, first_guess, packing_parameter
from .methods import METHODS
from .problem import Prepared, make_spec, make_target, make_test_params
from .result import Evaluation, Status, finish
from .rundir import RunDirectory, settings_sha256
from .sensitivity import probe_jacobian
from .settings import LEGACY_DEFAULTS, Settings
from .twostage import surrogate_options, two_stage

log = logging.getLogger(__name__)


def _guess_radius(s: Settings, packing: Packing | None) -> float:
    if packing is not None:
        import numpy as np

        return float(np.median(packing.radii))
    return s.radius if s.rmax is None else 0.5 * (s.radius + s.rmax)


def prepare(s: Settings, sim: Simulator, rundir: RunDirectory | None, progress: ProgressFn | None,
            packing: Packing | None = None) -> Prepared:
    """Target, packing and first guess of a run (compacting the packing if needed).

    ``packing`` is the packing of ``s.packing`` when given; otherwise a run directory's own
    compacted packing is read back, or a new one compacted (and saved there).
    """
    target = make_target(s)
    test = make_test_params(s)
    if packing is None and rundir is not None and rundir.packing_file.exists():
        packing = read_packing(rundir.packing_file)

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
        packer = packer_for(sim)
        if packer is not sim:
            log.info("%s cannot make packings: the %s engine compacts the specimen", sim.name, packer.name)
        packing = packer.make_packing(make_spec(s, kn_c, ks_c), progress)
        if rundir is not None:
            rundir.save_packing(packing)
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


#: The engine that compacts the specimen of a ``retest`` run whose simulator cannot make packings
#: (the ``linear`` engine tests a packing but does not compact one).
DEFAULT_PACKER = "numba"


def packer_for(sim: Simulator) -> Simulator:
    """``sim`` if it makes packings, else the :data:`DEFAULT_PACKER` engine."""
    if sim.can_pack:
        return sim
    from simulators.registry import get_simulator

    return get_simulator(DEFAULT_PACKER)


def check_settings(s: Settings, sim: Simulator) -> tuple[Settings, Packing | None]:
    """Everything that can be refused before a run creates anything.

    Returns the settings with the packing path made absolute, and the packing file's packing
    (``None`` without ``s.packing``).

    Raises
    ------
    CalibError, SimulatorError
        An unreachable target, an unsupported dimension, test or mode, or a bad packing file.
    """
    if s.packing:
        s = s.replace(packing=os.path.abspath(s.packing))
    make_target(s)
    sim.check_dim(s.dim)
    sim.check_options(s.options)  # an unknown --option is refused here, not at the first evaluation
    for t in ELASTIC.tests:
        sim.check_test(t)
    if s.mode == "recompact" and not sim.can_pack:
        raise CalibError(f"simulator {sim.name!r} cannot make packings; use mode 'retest' with a packing")
    packing = None
    if not s.packing:
        make_spec(s, 1.0, 1.0)  # the specimen to generate (n, radii, stress) is valid
        packer_for(sim).check_dim(s.dim)
    else:
        packing = read_packing(s.packing, box=s.box, stress=s.stress, dim=s.dim)
        if packing.dim != s.dim:
            raise CalibError(f"packing {s.packing!r} is {packing.dim}D but dim = {s.dim}; "
                             f"give --dim {packing.dim}")
    return s, packing


def open_run(rundir: RunDirectory, s: Settings, case: str | None, new: bool = False) -> bool:
    """Lock the run directory, then create the run, or check that the run there has these inputs.

    The lock (:meth:`RunDirectory.lock`) is taken first and held until the caller releases it (or
    the process ends), so a second process on the same directory is refused before it reads or
    writes anything.

    Parameters
    ----------
    new : bool
        Refuse a directory that already holds a run (``-o``), rather than resuming it.

    Returns
    -------
    bool
        Whether the run was created here.
    """
    rundir.lock()
    if not rundir.holds_run():
        try:
            rundir.create(s.as_dict(), case, s.packing)
        except BaseException:
            rundir.discard_new()
            raise
        return True
    if new:
        rundir.check_new()
    cfg = rundir.read_config()
    stored = cfg.get("inputs", {}).get("settings_sha256")
    old = cfg["settings"] if "version" in cfg else {**LEGACY_DEFAULTS, **cfg["settings"]}
    if (settings_sha256(s.as_dict()) != stored) if stored else (old != s.as_dict()):
        changed = sorted(k for k, v in s.as_dict().items() if old.get(k) != v)
        raise RunDirectoryError(
            f"run directory {str(rundir.path)!r} holds a run with other settings"
            + (f" ({', '.join(changed)} differ)" if changed else "")
            + "; resume it with its own settings (--resume) or choose another -o")
    rundir.check_inputs(cfg)
    return False


def run_calibration(s: Settings, sim: Simulator, rundir: RunDirectory | None = None,
                    progress: ProgressFn | None = None, on_evaluation=None, case: str | None = None,
                    probe: bool = False, new_run: bool = False):
    """Calibrate per ``s`` through ``sim``; resumes from ``rundir``'s history if it has one.

    Everything is checked before ``rundir`` is created (:func:`check_settings`); an existing
    ``rundir`` must hold a run with the same settings and unchanged packings (:func:`open_run`).
    ``rundir`` is locked for this process from then on: the caller releases it
    (:meth:`RunDirectory.release`) once it has written the result files, or the process's end does.

    Parameters
    ----------
    on_evaluation : callable or None
        ``(Evaluation, ElasticResult or None, cached: bool)`` after each evaluation.
    case : str or None
        The preset the settings came from (recorded in ``config.json``).
    probe : bool
        Measure the Jacobian at the answer by central differences (:func:`calib.sensitivity.probe_jacobian`)
        on the surrogate of a two-stage run, else on ``sim``, instead of keeping the method's own;
        the probe's evaluations are not written to the history.
    new_run : bool
        ``rundir`` must not hold a run yet (``stiffcal calibrate -o``); checked under its lock.

    Returns
    -------
    result : CalibrationResult
        ``status`` is :attr:`Status.INTERRUPTED` when a signal stopped the run after at least
        one evaluation (the history holds every finished one; resume to go on).
    last : ElasticResult or None
        The tests of the last evaluation run in this process (None if all were resumed).
    """
    s, given = check_settings(s, sim)
    sur, why = choose_surrogate(s, sim)
    method = METHODS[s.method]
    created = open_run(rundir, s, case, new=new_run) if rundir is not None else False
    try:
        prep = prepare(s, sim, rundir, progress, given)
    except (CalibError, SimulatorError, OSError):
        if created:  # refused before any evaluation: leave nothing that blocks the corrected command
            rundir.discard_new()
        raise
    # said once every input was accepted, so that a refused command prints its one error line only
    for w in target_warnings(make_target(s), s.stress):
        log.warning("%s", w.message)
    if why:
        log.warning("%s", why)
    rows = rundir.read_history() if rundir is not None else []

    def cache(name: str) -> dict:
        return {(h.kn, h.ks): h for h in rows if h.engine in (name, "")}

    hist: list[Evaluation] = []
    fallbacks: dict[str, list[Evaluation]] = {}

    def record(ev: Evaluation, res, cached: bool) -> None:
        if ev.engine == sim.name:
            hist.append(ev)
        if res is not None:
            for d in fallback_warnings(res):
                fallbacks.setdefault(d.code, []).append(ev)
        if rundir is not None and not cached:
            rundir.append(ev)
        if on_evaluation and ev.engine == sim.name:
            on_evaluation(ev, res, cached)

    # every judged evaluation also unloads (Fig. 5: the check that the answer is elastic at the tested
    # strain, ``not_returned``); the loading branch, hence E*, nu*, is the same bit for bit
    ev = DemEvaluator(simulator=sim, target=prep.target, mode=s.mode, test=prep.test.replace(unload=True),
                      packing=prep.packing, spec=prep.spec, progress=progress, cache=cache(sim.name),
                      on_result=record)
    k0 = (prep.guess["kn"], prep.guess["ks"])
    sev = None
    try:
        if sur is None:
            res = method.run(ev, k0, s, prep)
        else:
            sev = DemEvaluator(simulator=sur, target=prep.target, mode=s.mode,
                               test=prep.test.replace(options=surrogate_options(sur.name, prep.packing)),
                               packing=prep.packing, spec=prep.spec, cache=cache(sur.name), on_result=record)
            res = two_stage(ev, sev, k0, s, prep, method)
    except KeyboardInterrupt:
        if not hist:
            raise
        where = f" --resume {rundir.path}" if rundir is not None else ""
        res = finish(hist, Status.INTERRUPTED, len(hist) - 1,
                     f"interrupted after {len(hist)} evaluations; continue with stiffcal calibrate{where}",
                     s.method)
    except RunError as exc:  # the tests failed at a point the method asked for: report the best so far
        if not hist:
            if created:
                rundir.discard_new()
            raise
        res = finish(hist, Status.NO_PROGRESS, len(hist) - 1, f"the tests failed at a point the method "
                     f"asked for ({exc})", s.method)
    res = replace(res, mode=s.mode, initial=prep.guess)
    if probe and res.history and res.status is not Status.INTERRUPTED:
        on = sev if sev is not None else ev
        pev = DemEvaluator(simulator=on.simulator, target=prep.target, mode=s.mode, test=on.test.replace(unload=False),
                           packing=prep.packing, spec=prep.spec, progress=progress)
        res = replace(res, jacobian=probe_jacobian(pev, res.x, prep.target, engine=on.simulator.name))
    flags = calibration_warnings(res, ev.last, target=prep.target, friction=s.friction, stress=s.stress)
    for code, evs in fallbacks.items():  # every evaluation's engine fallbacks, not only the last's
        where = "; ".join(f"{e.engine} at Kn = {e.kn:.6g}, Ks = {e.ks:.6g}" for e in evs[:4])
        more = f" and {len(evs) - 4} more" if len(evs) > 4 else ""
        flags = [f for f in flags if f["code"] != code] + [{
            "code": code, "message": f"{len(evs)} evaluation(s) fell back ({where}{more}): {FALLBACKS[code]}",
            "value": float(len(evs)), "limit": 0.0, "test": None}]
    if why:
        flags.insert(0, {"code": "no_surrogate", "message": why})
    if res.surrogate.get("fallback"):
        flags.insert(0, {"code": "surrogate_fallback", "message": "the two-stage calibration fell back to "
                         f"the direct method: {res.surrogate['fallback']}"})
    return replace(res, warnings=tuple(flags)), ev.last


def choose_surrogate(s: Settings, sim: Simulator) -> tuple[Simulator | None, str]:
    """The surrogate engine of a two-stage run (or None), and why none when one was asked for.

    ``auto`` uses ``linear`` for every other simulator in ``retest`` mode; a named surrogate
    must support the dimension and both tests.
    """
    from simulators.registry import get_simulator

    name = s.surrogate
    if name in ("none", "", None):
        return None, ""
    if name == "auto":
        if sim.name == "linear":
            return None, ""
        name = "linear"
    if name == sim.name:
        return None, ""
    if s.mode != "retest":
        why = (f"surrogate {name!r} not used: mode {s.mode!r} compacts a new packing at every "
               "evaluation, and a surrogate needs one fixed packing (mode 'retest')")
        return None, (why if s.surrogate != "auto" else "")
    try:
        sur = get_simulator(name)
        sur.check_dim(s.dim)
        for t in ELASTIC.tests:
            sur.check_test(t)
    except SimulatorError as exc:
        if s.surrogate != "auto":
            raise
        return None, f"no surrogate: {exc}; the method runs on {sim.name!r} alone"
    return sur, ""
