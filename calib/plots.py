"""Pictures of a calibration: the convergence history (Fig. 13) and the stress-strain curves (Fig. 5).

:func:`plot_convergence` draws, against the evaluation number, the measured E*/E and nu*/nu
with the target and the band the tolerance allows, the stiffnesses Kn and Ks in N/m, and the
error function L (Eq. 35) on a log scale. A two-stage run (:mod:`calib.twostage`) is drawn
whole: its surrogate's search steps (open markers, dotted) and its judge's evaluations (filled,
solid), against their order in the run (:func:`convergence_series` prepares the series). The stress-strain figure and the curves CSV are the
ones ``stiffcal test`` writes (:mod:`calib.curves`); :func:`plot_stress_strain` and
:func:`write_curves_csv` are re-exported here for the calibration's run directory.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from .curves import plot_stress_strain, write_curves_csv
from .figures import pyplot, save_figure

__all__ = ["StageSeries", "convergence_figure", "convergence_series", "plot_convergence", "plot_stress_strain",
           "write_curves_csv", "tolerance_band"]


def tolerance_band(tol: float, beta: float) -> float:
    """Half-width of the band of E*/E (or nu*/nu) around 1 inside which ``L < tol`` is possible.

    ``L = beta1 (E*/E - 1)^2 + beta2 (nu*/nu - 1)^2 < tol`` needs ``|E*/E - 1| < sqrt(tol / beta1)``
    (and likewise for nu): the band of each ratio when the other term is zero.

    Parameters
    ----------
    tol : float
        Tolerance on L (Eq. 35).
    beta : float
        Weight of the term, in (0, 1].
    """
    return math.sqrt(tol / beta) if beta > 0 else math.inf


@dataclass(frozen=True)
class StageSeries:
    """The evaluations of one engine of a run, as the convergence figure draws them.

    Attributes
    ----------
    engine : str
    judge : bool
        True for the engine whose evaluations decide convergence (the simulator); False for a
        two-stage run's surrogate, which searches.
    step : tuple of int, shape (m,)
        Position of each evaluation in the run's order (0-based, both engines counted): the x axis.
    index : tuple of int, shape (m,)
        The engine's own evaluation number of each.
    E_ratio, nu_ratio : tuple of float, shape (m,)
        ``E*/E`` and ``nu*/nu`` against the run's target (a corrected surrogate stage aims at a
        shifted target, so its points settle beside 1).
    kn, ks : tuple of float, shape (m,)
        Stiffnesses, N/m.
    error : tuple of float, shape (m,)
        L (Eq. 35) against the run's target.
    """

    engine: str
    judge: bool
    step: tuple
    index: tuple
    E_ratio: tuple
    nu_ratio: tuple
    kn: tuple
    ks: tuple
    error: tuple


def convergence_series(history, judge: str | None = None) -> list[StageSeries]:
    """Split a run's evaluations into one :class:`StageSeries` per engine, judge first.

    Parameters
    ----------
    history : sequence of Evaluation
        Every evaluation in the order run: a run directory's ``history.csv``
        (:meth:`calib.rundir.RunDirectory.read_history`) holds the surrogate's rows too.
    judge : str, optional
        The judging engine (default: the engine of the last evaluation); rows of an engine named
        ``""`` (histories written before the engine was kept) count as the judge's.
    """
    history = list(history)
    if judge is None:
        judge = history[-1].engine if history else ""
    order: dict[str, list[tuple[int, object]]] = {}
    for step, h in enumerate(history):
        order.setdefault(h.engine or judge, []).append((step, h))
    out = []
    for engine in sorted(order, key=lambda e: (e != judge, e)):
        pts = order[engine]
        out.append(StageSeries(
            engine=engine, judge=engine == judge, step=tuple(k for k, _ in pts),
            index=tuple(h.index for _, h in pts), E_ratio=tuple(1 + h.E_error for _, h in pts),
            nu_ratio=tuple(1 + h.nu_error for _, h in pts), kn=tuple(h.kn for _, h in pts),
            ks=tuple(h.ks for _, h in pts), error=tuple(max(h.error, 1e-16) for _, h in pts)))
    return out


def _style(stage: StageSeries) -> dict:
    """Judge: filled markers, solid line; surrogate: small open markers, dotted line."""
    if stage.judge:
        return dict(ls="-", ms=6, lw=1.4)
    return dict(ls=":", ms=4, lw=0.9, mfc="none", alpha=0.85)


def _role(stage: StageSeries) -> str:
    return f"{stage.engine or 'judge'} (judge)" if stage.judge else f"{stage.engine} (surrogate)"


def convergence_figure(history, title: str = "", *, target=None, tol: float | None = None,
                       judge: str | None = None):
    """The convergence figure of a calibration as a matplotlib Figure (not saved).

    Both stages of a two-stage run are drawn against the order of evaluation: the surrogate's
    search steps (open markers, dotted) and the judge's evaluations (filled, solid).

    Parameters
    ----------
    history : sequence of Evaluation
        Every evaluation in the order run, of every engine (:func:`convergence_series`).
    title : str
    target : Target, optional
        Gives the weights of Eq. 35 (for the band) and whether nu is calibrated.
    tol : float, optional
        Tolerance on L; draws the band and the line L = tol.
    judge : str, optional
        The judging engine (default: the engine of the last evaluation).
    """
    from matplotlib.ticker import MaxNLocator

    plt = pyplot()
    stages = convergence_series(history, judge)
    b1, b2 = (target.beta1, target.beta2) if target is not None else (0.5, 0.5)
    uses_nu = (target.uses_nu if target is not None
               else any(v != 1 for st in stages for v in st.nu_ratio))
    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(12, 4.0))
    two = len(stages) > 1

    a1.axhline(1.0, color="k", lw=0.8)
    quantities = [("E*/E", "E_ratio", "C0", "o", b1)]
    if uses_nu:
        quantities.append((r"$\nu$*/$\nu$", "nu_ratio", "C1", "s", b2))
    for st in stages:
        for label, attr, c, m, _ in quantities:
            a1.plot(st.step, getattr(st, attr), marker=m, color=c, **_style(st),
                    label=f"{label}, {_role(st)}" if two else label)
    widths = [tolerance_band(tol, beta) for *_, beta in quantities] if tol is not None else []
    shared = len(set(widths)) == 1
    for (label, _, c, _, _), w in zip(quantities, widths):
        if not (shared and label != quantities[0][0]):
            a1.axhspan(1 - w, 1 + w, color="0.5" if shared else c, alpha=0.2, lw=0,
                       label=(f"L < {tol:g} needs ±{100 * w:.2g}%" if shared
                              else f"{label}: L < {tol:g} needs ±{100 * w:.2g}%"))
    a1.set_ylabel("measured / target")
    a1.set_title("E*/E and $\\nu$*/$\\nu$ against the target (1)", fontsize=9)
    a1.legend(fontsize=7)

    for st in stages:
        role = f", {_role(st)}" if two else ""
        a2.plot(st.step, st.kn, marker="o", color="C2", **_style(st), label="Kn" + role)
        a2.plot(st.step, st.ks, marker="s", color="C3", **_style(st), label="Ks" + role)
    a2.set_ylabel("contact stiffness (N/m)")
    a2.set_title("stiffnesses tried", fontsize=9)
    a2.legend(fontsize=7)

    for st in stages:
        a3.semilogy(st.step, st.error, marker="o", color="C4" if st.judge else "C7", **_style(st),
                    label="L" + (f", {_role(st)}" if two else ""))
    if tol is not None:
        a3.axhline(tol, color="k", ls="--", lw=0.8, label=f"tolerance {tol:g}")
    a3.set_ylabel("error function L (Eq. 35)")
    a3.set_title("L, log scale", fontsize=9)
    a3.legend(fontsize=7)

    last = max((k for st in stages for k in st.step), default=0)
    xlabel = "evaluation, in the order run (both engines)" if two else "evaluation"
    for a in (a1, a2, a3):
        a.set_xlabel(xlabel)
        a.set_xlim(-0.5, last + 0.5)
        a.xaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
        a.grid(True, which="both", alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_convergence(history, path: str | os.PathLike, title: str = "", *, target=None,
                     tol: float | None = None, judge: str | None = None) -> Path:
    """The convergence figure of a calibration (:func:`convergence_figure`) as a PNG, written
    atomically; return the path.

    Parameters
    ----------
    history : sequence of Evaluation
        Every evaluation in the order run, of every engine (``E_error = E*/E - 1``,
        ``nu_error``, ``kn``, ``ks`` N/m, ``error`` L, ``engine``).
    path : str or path-like
    title, target, tol, judge
        As for :func:`convergence_figure`.
    """
    return save_figure(convergence_figure(history, title, target=target, tol=tol, judge=judge), path)
