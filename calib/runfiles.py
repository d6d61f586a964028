"""The files a finished calibration leaves in its run directory, written in one place.

``result.json`` (the result's :meth:`~calib.result.CalibrationResult.as_dict` plus the run
directory, simulator and convention), ``convergence.png`` (Fig. 13, every row of the history:
both stages of a two-stage run), and, when the last judged evaluation ran in this process,
``stress_strain.png`` and ``curves.csv`` (loading and unloading). ``stiffcal
calibrate``, each seed of an ensemble (:mod:`calib.ensemble`) and :func:`calib.api.calibrate`
write them through :func:`write_run_files`; nothing is written after an interruption.
"""

from __future__ import annotations

from .problem import make_target
from .result import CalibrationResult, Status
from .rundir import RunDirectory
from .settings import Settings


def result_record(result: CalibrationResult, settings: Settings, rundir: RunDirectory | None) -> dict:
    """The ``result.json`` / ``--json`` object of a calibration."""
    d = result.as_dict()
    d["run_directory"] = str(rundir.path.resolve()) if rundir is not None else None
    d["simulator"] = settings.simulator
    d["convention"] = make_target(settings).convention
    return d


def write_run_files(rundir: RunDirectory, result: CalibrationResult, last, settings: Settings,
                    case: str | None = None, figures: bool = True) -> dict:
    """Write ``result.json`` and the figures of a finished run; return the result record.

    Parameters
    ----------
    rundir : RunDirectory
    result : CalibrationResult
        Not :attr:`Status.INTERRUPTED` (an interrupted run leaves only its history).
    last : ElasticResult or None
        The tests of the last evaluation run in this process (``None``: no curves to draw).
    settings : Settings
    case : str or None
        Named in the convergence figure's title.
    figures : bool
        Also draw ``convergence.png`` and ``stress_strain.png`` (``curves.csv`` is always written).
    """
    from .plots import plot_convergence, plot_stress_strain, write_curves_csv

    if result.status is Status.INTERRUPTED:
        raise ValueError("an interrupted run writes no result files; resume it")
    d = result_record(result, settings, rundir)
    rundir.write_result(d)
    if result.history and figures:
        rows = rundir.read_history() or list(result.history)  # both engines' rows, in the order run
        two = result.surrogate.get("evaluations")
        plot_convergence(rows, rundir.path / "convergence.png", target=make_target(settings), tol=settings.tol,
                         judge=settings.simulator,
                         title=f"{case or 'calibrate'}: {result.method}/{result.mode}"
                               + (f", two-stage: {result.nfev} {settings.simulator} evaluation(s) judged, "
                                  f"{two} of the surrogate searched" if two else ""))
    if last is not None:
        if figures:
            plot_stress_strain(last, rundir.path / "stress_strain.png",
                               caption=f"{case or 'calibrate'}: {curves_caption(result, last)}")
        write_curves_csv(last, rundir.path / "curves.csv")
    return d


def curves_caption(result: CalibrationResult, last) -> str:
    """Which evaluation ``last`` (the tests drawn in ``stress_strain.png``) is: its engine, number and
    stiffnesses, and whether it is the answer.

    Parameters
    ----------
    result : CalibrationResult
    last : ElasticResult
        Matched to its row of ``result.history`` by its E* and nu* (the same doubles).
    """
    engine = last.constant.engine
    row = next((h for h in reversed(result.history) if h.E == last.E and h.nu == last.nu), None)
    if row is None:
        return f"the last {engine} evaluation run"
    answer = (row.kn, row.ks) == (result.x["kn"], result.x["ks"])
    return (f"{engine} evaluation {row.index}" + (" (the answer)" if answer else " (the last run; not the answer)")
            + f", Kn = {row.kn:.6g} N/m, Ks = {row.ks:.6g} N/m")
