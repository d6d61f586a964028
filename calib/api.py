"""stiffcal as a Python library: evaluate E*, nu* at given stiffnesses, calibrate, and the rest.

Every function takes the settings of ``stiffcal calibrate`` as keyword arguments (the fields of
:class:`calib.settings.Settings`, e.g. ``friction=1.0, strain=5e-4, stress=1e6,
convention="paper"``), merged over the built-in ``default`` case (or ``case="paper-1"``) exactly
as the command line merges its options, and builds the tests through the same
:func:`calib.problem.make_test_params`. So ``evaluate(packing, kn, ks, **s)`` gives the E*,
nu* that a calibration with settings ``s`` measures at ``(kn, ks)``.

Failures are exceptions, never NaN: bad input raises :class:`calib.errors.CalibError` or
:class:`simulators.errors.SetupError` (both ``ValueError``), a run that fails raises
:class:`simulators.errors.RunError`. Non-convergence is not a failure: :func:`calibrate` returns
the :class:`~calib.result.CalibrationResult` with ``success = False`` and the best point (scipy's
convention). Engine fallbacks (e.g. the linear engine's failed re-equilibration) are on the
result's ``warnings``.

>>> from calib import api                                              # doctest: +SKIP
>>> r = api.evaluate("p.npz", 1e8, 5e7, simulator="linear")            # doctest: +SKIP
>>> r.E, r.nu, [w["code"] for w in r.warnings]                         # doctest: +SKIP
>>> res = api.calibrate(simulator="linear", packing="p.npz", E=2e7, nu=0.15)   # doctest: +SKIP
>>> res.x, res.sensitivity["dKn_dE"]                                   # doctest: +SKIP

``docs/api.md`` shows a script and a GrainLearning callback (:func:`grainlearning_callback`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Callable

from simulators.packing import Packing

from .settings import PRESETS, Settings, from_preset

__all__ = ["Response", "settings", "evaluate", "calibrate", "calibrate_ensemble", "scan", "grainlearning_callback"]


@dataclass(frozen=True)
class Response:
    """E*, nu* of one packing at ``(kn, ks)`` (what :func:`evaluate` returns).

    Attributes
    ----------
    kn, ks : float
        N/m.
    E, nu, nu_direct : float
        In ``convention`` (nu from the slope ratio, Eqs. 26-27; nu_direct from the lateral strain).
    convention, dim, engine : str, int, str
    lateral_ratio : float
        ``-deps_lat / deps_ax`` of the constant-stress test (keeps the sign Eqs. 26-27 lose).
    porosity, coordination : float
    contacts : int
    warnings : tuple of dict
        :func:`simulators.diagnostics.elastic_warnings`, engine fallbacks included.
    elastic : ElasticResult
        Everything the tests gave (curves, slopes, every 2D convention).
    """

    kn: float
    ks: float
    E: float
    nu: float
    nu_direct: float
    convention: str
    dim: int
    engine: str
    lateral_ratio: float
    porosity: float
    coordination: float
    contacts: int
    warnings: tuple
    elastic: Any

    def as_dict(self) -> dict:
        """JSON-ready (without the full test results)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "elastic"} | {
            "warnings": [dict(w) for w in self.warnings]}


def _number(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """A stiffness-like argument: one real number in (0, inf) (``[0, inf)`` with ``allow_zero``)
    as a float; :class:`~simulators.errors.SetupError` naming ``name`` for anything else (text,
    ``None``, a list, a dict, an array, a bool), never the ``TypeError`` of ``float()``."""
    from simulators.errors import check_positive

    return check_positive(name, value, allow_zero=allow_zero)


def _path(name: str, value: Any, *, optional: bool = False) -> str | None:
    """A path argument (str or PathLike) as ``str``; :class:`CalibError` naming ``name`` otherwise."""
    from simulators.reading import input_path

    from .errors import CalibError

    if value is None and optional:
        return None
    return input_path(value, name, CalibError)


def _callable(name: str, value: Any) -> Any:
    """``None`` or a callable; :class:`CalibError` naming ``name`` otherwise."""
    from .errors import CalibError

    if value is not None and not callable(value):
        raise CalibError(f"{name} must be a function (or None), got {type(value).__name__} {value!r:.40}")
    return value


def _flag(name: str, value: Any) -> bool:
    """A ``True``/``False`` argument (numpy booleans too); :class:`CalibError` otherwise."""
    from .errors import CalibError

    if type(value).__name__ not in ("bool", "bool_"):
        raise CalibError(f"{name} must be True or False, got {type(value).__name__} {value!r:.40}")
    return bool(value)


def _count(name: str, value: Any) -> int:
    """An integer >= 1 (``np.int64`` too); :class:`CalibError` naming ``name`` otherwise."""
    import numbers

    from .errors import CalibError

    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise CalibError(f"{name} = {value!r:.40} must be an integer >= 1")
    return int(value)


def _name(name: str, value: Any, *, optional: bool = False) -> str | None:
    """A text argument (an engine or preset name); :class:`CalibError` naming ``name`` otherwise."""
    from .errors import CalibError

    if value is None and optional:
        return None
    if not isinstance(value, str):
        raise CalibError(f"{name} must be a name (text), got {type(value).__name__} {value!r:.40}")
    return value


def _packing_arg(packing: Any) -> Packing | str:
    """A :class:`Packing` or a packing file path; :class:`CalibError` naming ``packing`` otherwise."""
    if isinstance(packing, Packing):
        return packing
    return _path("packing (a Packing or a packing file path)", packing)


def settings(case: str | None = None, **overrides: Any) -> Settings:
    """:class:`Settings` as ``stiffcal calibrate`` builds them: ``case`` (default ``default``) < ``overrides``.

    Raises
    ------
    CalibError
        An unknown setting (naming the valid ones) or a bad value.
    """
    from .errors import CalibError

    unknown = sorted(set(overrides) - set(Settings.__dataclass_fields__))
    if unknown:
        raise CalibError(f"unknown settings: {', '.join(unknown)}; valid: {', '.join(Settings.__dataclass_fields__)}")
    case = _name("case", case, optional=True)
    if overrides.get("packing") is not None:
        overrides = dict(overrides, packing=_path("packing", overrides["packing"]))
    from .inputs import packing_file_settings

    over = packing_file_settings({k: v for k, v in overrides.items() if v is not None or k in ("nu", "rmax")})
    if case is not None:
        return from_preset(case, **over)
    return Settings(**{**PRESETS["default"], **over})


def evaluate(packing: Packing | str | os.PathLike, kn: float, ks: float, simulator: str = "numba", *,
             case: str | None = None, progress=None, **settings_: Any) -> Response:
    """Both small-strain tests of ``packing`` at ``(kn, ks)`` through ``simulator``, as a calibration runs them.

    Parameters
    ----------
    packing : Packing or path
        A packing, or a file in any format :func:`simulators.io.load_packing` reads (its own
        dimension and confining stress are used unless ``dim`` / ``stress`` are given).
    kn, ks : float
        Contact stiffnesses, N/m.
    simulator : str
        A registered engine (``numba``, ``pymunk``, ``linear``, ...).
    case : str, optional
        A preset whose settings to start from.
    **settings_
        Fields of :class:`Settings` (``friction``, ``strain``, ``damping``, ``stress``,
        ``options``, ``convention``, ``E``/``nu`` are irrelevant here).

    Raises
    ------
    SetupError, CalibError
        Bad input (unknown setting, engine, dimension, packing file).
    RunError
        The tests failed or give no real E or nu.
    """
    from simulators.diagnostics import elastic_warnings
    from simulators.errors import SetupError
    from simulators.io import load_packing
    from simulators.measure import measure_elastic
    from simulators.registry import get_simulator

    from .problem import make_target, make_test_params

    packing = _packing_arg(packing)
    kn, ks = _number("kn", kn), _number("ks", ks, allow_zero=True)
    simulator = _name("simulator", simulator)
    progress = _callable("progress", progress)
    if not isinstance(packing, Packing):
        s0 = settings(case, simulator=simulator, packing=packing, **settings_)
        packing = load_packing(s0.packing, box=s0.box, stress=s0.stress, dim=s0.dim)
    else:
        over = {"dim": packing.dim, **({"stress": packing.stress} if packing.stress > 0 else {}), **settings_}
        s0 = settings(case, simulator=simulator, **over)
    sim = get_simulator(s0.simulator)
    if packing.dim != s0.dim:
        raise SetupError(f"the packing is {packing.dim}D but dim = {s0.dim}")
    res = measure_elastic(sim, packing, make_test_params(s0, float(kn), float(ks)), make_target(s0).convention,
                          progress)
    st = res.stats
    ws = tuple(w.as_dict() for w in elastic_warnings(res, friction=s0.friction, kn=float(kn)))
    return Response(kn=float(kn), ks=float(ks), E=res.E, nu=res.nu, nu_direct=res.nu_direct, convention=res.convention,
                    dim=res.dim, engine=sim.name, lateral_ratio=float(res.constant.lateral_ratio),
                    porosity=st.porosity, coordination=st.coordination, contacts=st.n_contacts, warnings=ws,
                    elastic=res)


def calibrate(*, case: str | None = None, out: str | os.PathLike | None = None, probe: bool = False,
              progress=None, on_evaluation: Callable | None = None, **settings_: Any):
    """Calibrate Kn, Ks per the settings; returns the :class:`~calib.result.CalibrationResult`.

    Parameters
    ----------
    case : str, optional
        A preset (``default``, ``paper-1`` ...) to start from.
    out : path, optional
        A run directory: created with every file ``stiffcal calibrate`` writes, or resumed if it
        holds a run with these settings. ``None``: nothing is written.
    probe : bool
        Measure the sensitivity's Jacobian at the answer (``--sensitivity probe``).
    progress, on_evaluation : callable, optional
        ``progress(stage, done, total[, info])``; ``on_evaluation(Evaluation, ElasticResult or None, cached)``.
    **settings_
        Fields of :class:`Settings`.

    Raises
    ------
    CalibError, SetupError
        Bad settings (nothing is created).
    RunError
        The tests failed before a first evaluation (later failures end the run with status
        ``NO_PROGRESS`` at its best point).
    KeyboardInterrupt
        Before the first evaluation; later an interrupt returns status ``INTERRUPTED``.
    """
    from simulators.registry import get_simulator

    from .calibrate import run_calibration
    from .result import Status
    from .rundir import RunDirectory
    from .runfiles import write_run_files

    out = _path("out", out, optional=True)
    probe = _flag("probe", probe)
    progress, on_evaluation = _callable("progress", progress), _callable("on_evaluation", on_evaluation)
    s = settings(case, **settings_)
    rundir = RunDirectory(out) if out is not None else None
    try:
        res, last = run_calibration(s, get_simulator(s.simulator), rundir, progress, on_evaluation, case=case,
                                    probe=probe)
        if rundir is not None and res.status is not Status.INTERRUPTED:
            write_run_files(rundir, res, last, s, case)
    finally:
        if rundir is not None:
            rundir.release()
    return res


def calibrate_ensemble(seeds, out: str | os.PathLike, *, workers: int = 1, case: str | None = None,
                       probe: bool = False, progress=None, **settings_: Any):
    """One calibration per seed and the material answer (:func:`calib.ensemble.run_ensemble`); writes
    ``out/ensemble.json`` and returns the :class:`~calib.ensemble.EnsembleResult`."""
    from .ensemble import run_ensemble
    from .ensemble_report import record, write

    out = _path("out", out)
    workers, probe, progress = _count("workers", workers), _flag("probe", probe), _callable("progress", progress)
    s = settings(case, **settings_)
    er = run_ensemble(s, seeds, out, workers=workers, case=case, progress=progress, probe=probe)
    if not er.interrupted:
        write(record(er, s, out), out)
    return er


def scan(run_dir: str | os.PathLike, *, engine: str = "linear", ratios=None, workers: int = 1, progress=None):
    """The uniqueness scan of a finished run directory (:func:`calib.uniqueness_run.scan_run_directory`)."""
    import numpy as np

    from .errors import CalibError

    from simulators.packing import numeric_array

    from .uniqueness import RATIOS
    from .uniqueness_run import scan_run_directory

    run_dir, engine = _path("run_dir", run_dir), _name("engine", engine)
    workers, progress = _count("workers", workers), _callable("progress", progress)
    if ratios is not None:
        r = numeric_array("ratios", ratios).reshape(-1)
        if r.size < 3 or not (np.all(np.isfinite(r)) and np.all(r > 0) and np.all(np.diff(r) > 0)):
            raise CalibError(f"ratios = {ratios!r:.60} must be at least 3 increasing Ks/Kn values in (0, inf)")
        ratios = [float(v) for v in r]
    return scan_run_directory(run_dir, engine=engine, ratios=RATIOS if ratios is None else ratios,
                              workers=workers, progress=progress)[0]


def grainlearning_callback(packing, *, E: float, nu: float, simulator: str = "linear",
                           on_failure: Callable | None = None, **settings_: Any) -> Callable:
    """A GrainLearning callback that evaluates each parameter sample ``(Kn, Ks)`` with :func:`evaluate`.

    GrainLearning (2.x) calls ``callback(calibration)`` once an iteration; the samples are the rows
    of ``calibration.system.param_data`` and the callback hands one array of shape
    ``(observables, steps)`` per sample to ``calibration.system.set_sim_data``. The observables here
    are ``E*/E`` and ``nu*/nu`` at one step (so ``obs_data = [[1.0], [1.0]]``, ``obs_names =
    ["E/E_target", "nu/nu_target"]``, ``ctrl_data = [0]``); the parameters are ``Kn`` and ``Ks`` in
    N/m, in that order.

    Parameters
    ----------
    packing : Packing or path
        Loaded once.
    E, nu : float
        The target the observables are scaled by.
    simulator : str
    on_failure : callable, optional
        ``on_failure(kn, ks, exc) -> (E_ratio, nu_ratio)`` for a sample whose tests fail; by
        default the failure is raised (GrainLearning stops), never passed on as NaN.
    **settings_
        As for :func:`evaluate`.
    """
    import numpy as np
    from simulators.errors import RunError, SetupError, check_range
    from simulators.io import load_packing

    E, nu = _number("E", E), check_range("nu", nu, -1.0, 0.5)
    if nu == 0:
        raise SetupError("nu = 0 cannot scale the observable nu*/nu; give the target's nonzero nu")
    simulator, on_failure = _name("simulator", simulator), _callable("on_failure", on_failure)
    pk = _packing_arg(packing)
    pk = pk if isinstance(pk, Packing) else load_packing(pk)
    log: list = []

    def run_sim(calib) -> None:
        data = []
        for kn, ks in np.asarray(calib.system.param_data, float)[:, :2]:
            try:
                r = evaluate(pk, kn, ks, simulator, **settings_)
                vals = (r.E / E, r.nu / nu)
                log.append(r)
            except RunError as exc:
                if on_failure is None:
                    raise
                vals = tuple(float(v) for v in on_failure(kn, ks, exc))
            data.append(np.array([[vals[0]], [vals[1]]], ndmin=2))
        calib.system.set_sim_data(data)

    run_sim.responses = log  # every Response evaluated, in order (warnings included)
    return run_sim
