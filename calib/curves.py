"""The curves of both small-strain tests: one CSV and one figure for ``test`` and ``calibrate``.

``stiffcal test --out-dir DIR`` writes ``DIR/curves.csv`` and ``DIR/curves.png``; a calibration
writes ``curves.csv`` and ``stress_strain.png`` of its last judged evaluation (every judged
evaluation unloads too, :func:`calib.calibrate.run_calibration`). Both call
:func:`write_curves_csv` and :func:`plot_stress_strain`, so the columns, digits, branches and
units are the same. The title names E and nu, the engine and the packing, and the boundary
(:func:`boundary_text`: rigid walls, how the axial and lateral walls are driven).

What is shown (Fig. 5 of Qu et al. 2019, plus where nu comes from)
-------------------------------------------------------------------
* Axial stress *increment* ``sigma_a - sigma_a(0)`` (the first sample is the equilibrated state
  at strain 0, where the axial stress is the confining stress) against axial strain, for both
  tests, loading and unloading, with the fitted slopes (Eqs. 24-25) in the legend.
* Lateral strain against axial strain of the constant-stress test, whose slope
  ``-deps_lat/deps_ax`` gives ``nu_direct``.

Compression is positive. In 2D stresses are forces per unit thickness over a wall length (Pa
for a 1 m thick slab) and the figure says so.

CSV columns (:data:`COLUMNS`): ``test, branch, sample, axial_strain, axial_stress_Pa,
axial_stress_increment_Pa, lateral_strain, lateral_stress_Pa``; ``branch`` is ``load`` for the
first ``n_loading`` samples and ``unload`` after; floats are written with ``repr`` (the
shortest text that reads back to the same double).
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path

import numpy as np

from simulators.atomic import atomic_open

from .figures import pyplot, save_figure

#: Columns of ``curves.csv``.
COLUMNS = ("test", "branch", "sample", "axial_strain", "axial_stress_Pa", "axial_stress_increment_Pa",
           "lateral_strain", "lateral_stress_Pa")

#: How each test is named in the figure.
TEST_LABELS = {"constant_stress": "constant lateral stress", "fixed_lateral": "fixed lateral walls"}


def tests_of(result) -> tuple:
    """The :class:`TestResult` objects of an ElasticResult, constant-stress first."""
    return (result.constant, result.fixed)


def curve_rows(result) -> list[tuple]:
    """The rows of ``curves.csv`` (without header) for both tests of ``result``.

    Returns
    -------
    list of tuple
        ``(test, branch, sample, eps_a, sigma_a Pa, sigma_a - sigma_a[0] Pa, eps_lat, sigma_lat Pa)``
        per recorded sample, loading then unloading, constant-stress test first.
    """
    rows = []
    for t in tests_of(result):
        sig = np.asarray(t.axial_stress, float)
        for k in range(len(sig)):
            rows.append((t.test, "load" if k < t.n_loading else "unload", k, float(t.axial_strain[k]),
                         float(sig[k]), float(sig[k] - sig[0]), float(t.lateral_strain[k]),
                         float(t.lateral_stress[k])))
    return rows


def write_curves_csv(result, path: str | os.PathLike) -> Path:
    """Write both tests' curves to ``path`` (atomically); return the path.

    Parameters
    ----------
    result : ElasticResult
    path : str or path-like
    """
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "w") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(COLUMNS)
        for row in curve_rows(result):
            w.writerow([v if isinstance(v, (str, int)) else repr(v) for v in row])
    return Path(path)


def read_curves_csv(path: str | os.PathLike) -> list[dict]:
    """Rows of a ``curves.csv`` as dicts with the numbers parsed (``sample`` an int)."""
    out = []
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            out.append({k: (v if k in ("test", "branch") else int(v) if k == "sample" else float(v))
                        for k, v in row.items()})
    return out


def _scale(values: np.ndarray, unit: str, prefixes: dict[int, str] | None = None) -> tuple[float, str]:
    """A factor and label putting ``values`` in a readable range: ``(1e3, "x 1e-3")`` or ``(1e-3, "kPa")``."""
    m = float(np.max(np.abs(values))) if len(values) else 0.0
    if prefixes is not None:  # stresses: Pa, kPa, MPa, GPa
        p = 0 if m <= 0 else min(max(int(math.floor(math.log10(m) / 3)) * 3, 0), 9)
        return 10.0 ** -p, prefixes[p] + unit
    p = 0 if m <= 0 else int(math.floor(math.log10(m)))
    return 10.0 ** -p, (f"$\\times 10^{{{p}}}$" if p else "")



def boundary_text(result) -> str:
    """How the walls of each test of ``result`` were driven, from the tests' declarations
    (:data:`simulators.labtests.LAB_TESTS`): one line for the figure's title.

    Parameters
    ----------
    result : ElasticResult
        Its tests' ``lateral_stress[0]`` (Pa) is quoted as the confining stress.
    """
    from simulators.labtests import LAB_TESTS

    parts = []
    for t in tests_of(result):
        lab = LAB_TESTS.get(t.test)
        if lab is not None:
            held = (f"servo-held at {float(t.lateral_stress[0]) / 1e6:.4g} MPa" if lab.lateral == "stress"
                    else "fixed")
            parts.append(f"{held} ({TEST_LABELS.get(t.test, t.test)})")
    unload = any(t.n_loading < len(t.axial_strain) for t in tests_of(result))
    return ("boundary: rigid walls, axial strain-controlled, " + ("loaded then unloaded" if unload else
            "loaded only (no unloading)") + "; lateral " + " or ".join(parts))


def plot_stress_strain(result, path: str | os.PathLike, title: str = "", caption: str = "") -> Path:
    """The stress-strain figure of both tests of ``result`` as a PNG (atomically); return the path.

    The title names the engine and the boundary (:func:`boundary_text`) under E and nu.

    Parameters
    ----------
    result : ElasticResult
    path : str or path-like
    title : str
        Replaces the default first line (E, nu, convention).
    caption : str
        A line above it (a calibration says which evaluation this is).
    """
    plt = pyplot()
    tests = tests_of(result)
    eps_all = np.concatenate([np.asarray(t.axial_strain, float) for t in tests])
    dsig_all = np.concatenate([np.asarray(t.axial_stress, float) - t.axial_stress[0] for t in tests])
    fx, xlab = _scale(eps_all, "")
    fy, ylab = _scale(dsig_all, "Pa", {0: "", 3: "k", 6: "M", 9: "G"})
    per = ", per unit thickness" if result.dim == 2 else ""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.6), gridspec_kw={"width_ratios": [1.25, 1]})
    for t, c in zip(tests, ("C0", "C1")):
        eps, sig = np.asarray(t.axial_strain, float), np.asarray(t.axial_stress, float)
        nl = t.n_loading
        a1.plot(eps[:nl] * fx, (sig[:nl] - sig[0]) * fy, "-", color=c, lw=1.6,
                label=f"{TEST_LABELS.get(t.test, t.test)}, loading: slope {t.slope:.4g} Pa")
        if nl < len(eps):
            su = "" if t.slope_unload is None else f": slope {t.slope_unload:.4g} Pa"
            a1.plot(eps[nl - 1:] * fx, (sig[nl - 1:] - sig[0]) * fy, "--", color=c, lw=1.2, alpha=0.8,
                    label=f"{TEST_LABELS.get(t.test, t.test)}, unloading{su}")
    a1.set_xlabel(f"axial strain {xlab} (compression +)")
    a1.set_ylabel(f"axial stress increment $\\Delta\\sigma_a$ ({ylab}{per})")
    a1.legend(fontsize=7.5, loc="upper left")
    a1.grid(True, alpha=0.3)
    a1.set_title("$\\Delta\\sigma_a = \\sigma_a - \\sigma_a(\\varepsilon_a = 0)$, both tests (Eqs. 24-25)",
                 fontsize=9)

    c = result.constant
    eps, lat = np.asarray(c.axial_strain, float), np.asarray(c.lateral_strain, float)
    fl, llab = _scale(lat, "")
    nl = c.n_loading
    conv = f" ({result.convention})" if result.dim == 2 else ""
    a2.plot(eps[:nl] * fx, lat[:nl] * fl, "-", color="C0", lw=1.6,
            label=f"loading: $-d\\varepsilon_{{lat}}/d\\varepsilon_a$ = {c.lateral_ratio:.4f}, "
                  f"$\\nu_{{direct}}$ = {result.nu_direct:.4f}{conv}")
    if nl < len(eps):
        a2.plot(eps[nl - 1:] * fx, lat[nl - 1:] * fl, "--", color="C0", lw=1.2, alpha=0.8, label="unloading")
    a2.set_xlabel(f"axial strain {xlab} (compression +)")
    a2.set_ylabel(f"lateral strain {llab} (compression +)")
    a2.legend(fontsize=7.5, loc="lower left")
    a2.grid(True, alpha=0.3)
    a2.set_title("constant lateral stress: lateral strain (gives $\\nu_{direct}$)", fontsize=9)

    st = c.stats
    head = title or (f"E = {result.E:.4g} Pa, $\\nu$ = {result.nu:.4f} (Eq. 27), "
                     f"$\\nu_{{direct}}$ = {result.nu_direct:.4f}{conv}")
    sub = (f"{c.engine} engine, {result.dim}D, {st.n_particles} particles, porosity {st.porosity:.4f}, "
           f"coordination {st.coordination:.2f}")
    lines = ([caption] if caption else []) + [head, sub, boundary_text(result)]
    fig.suptitle("\n".join(lines), fontsize=9.5)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.012 * len(lines)))
    return save_figure(fig, path)
