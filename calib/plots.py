"""Pictures of a calibration: convergence history (Fig. 13) and stress-strain curves (Fig. 5)."""

from __future__ import annotations

import csv
import os

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_convergence(history, path: str | os.PathLike, title: str = "") -> None:
    """Error function L (log scale) and normalised Kn, Ks against evaluation number."""
    plt = _pyplot()
    it = [h.index for h in history]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.6))
    a1.semilogy(it, [max(h.error, 1e-16) for h in history], "o-")
    a1.set_xlabel("evaluation")
    a1.set_ylabel("error function L (Eq. 35)")
    a1.grid(True, which="both", alpha=0.3)
    kn0, ks0 = history[0].kn, history[0].ks
    a2.plot(it, [h.kn / kn0 for h in history], "o-", label="Kn / Kn0")
    a2.plot(it, [h.ks / ks0 for h in history], "s-", label="Ks / Ks0")
    a2.set_xlabel("evaluation")
    from matplotlib.ticker import MaxNLocator

    for a in (a1, a2):
        a.xaxis.set_major_locator(MaxNLocator(integer=True))
    a2.legend()
    a2.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_stress_strain(result, path: str | os.PathLike, title: str = "") -> None:
    """Axial stress increment against axial strain of both tests of an ElasticResult."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.2, 4))
    for t, label in ((result.constant, "constant lateral stress"), (result.fixed, "fixed lateral walls")):
        eps, sig = np.asarray(t.axial_strain), np.asarray(t.axial_stress)
        ax.plot(eps * 1e3, (sig - sig[0]) / 1e3, ".-", ms=2,
                label=f"{label}: slope {t.slope / 1e6:.4g} MPa")
    ax.set_xlabel("axial strain (x 1e-3)")
    ax.set_ylabel("axial stress increment (kPa)")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    ax.set_title(title or f"E = {result.E / 1e6:.4g} MPa, nu = {result.nu:.4f} ({result.convention})", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_curves_csv(result, path: str | os.PathLike) -> None:
    """Both tests' curves as CSV: test, axial_strain, axial_stress, lateral_strain, lateral_stress."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["test", "axial_strain", "axial_stress_Pa", "lateral_strain", "lateral_stress_Pa"])
        for t in (result.constant, result.fixed):
            for row in zip(t.axial_strain, t.axial_stress, t.lateral_strain, t.lateral_stress):
                w.writerow([t.test, *(repr(float(v)) for v in row)])

