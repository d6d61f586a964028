"""The particle-size distributions of Table 2 of Qu et al. (2019) and their uniformity coefficient (Eq. 28).

Table 2 gives, for eight specimens, the range of particle *diameters*, the median diameter
``d50 = 0.18 m`` and a uniformity coefficient ``C_u``. Eq. 28 of the paper defines
``C_u = d60 / d40`` ("the diameters below 60% and 40% of the total particles").

Which distribution reproduces the printed numbers
-------------------------------------------------
Take the diameters **uniform by number** on ``[d_min, d_max]``, so the fraction passing is linear,
``d_p = d_min + p (d_max - d_min)``. Its median is the printed ``d50 = 0.18 m`` for every
specimen, and its ``d60 / d10`` -- the usual geotechnical uniformity coefficient -- equals the
printed ``C_u`` of all eight specimens to the printed two decimals (e.g. specimen 8:
``0.208 / 0.068 = 3.06``). Its ``d60 / d40`` does not (specimen 8: ``0.208 / 0.152 = 1.37``).
A distribution symmetric about ``d50`` with the printed values as ``d60 / d40`` would have 40%
of its particles in the outer 17-25% of the range at each end (specimen 8: above 0.271 m and
below 0.089 m), i.e. be bimodal, which nothing in the paper suggests. So this module reads Table 2 as uniform-by-number diameters whose
printed ``C_u`` is ``d60 / d10``, and reports both ratios (:func:`uniformity`); the ``C_u`` the
studies plot against is the printed one. Radii of the packings are half the diameters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simulators.spec import RadiusSpec

from ..errors import UsageError


@dataclass(frozen=True)
class Specimen:
    """One row of Table 2: diameters uniform by number on ``[size_min, size_max]``, m."""

    specimen: int
    size_min: float
    size_max: float
    d50: float
    cu_printed: float

    def quantile(self, p):
        """Diameter below which a fraction ``p`` of the particles (by number) lie, m."""
        return self.size_min + np.asarray(p, float) * (self.size_max - self.size_min)

    def radius_spec(self) -> RadiusSpec:
        """The :class:`~simulators.spec.RadiusSpec` of this distribution (radii = diameters / 2)."""
        if self.size_max == self.size_min:
            return RadiusSpec("mono", self.size_min / 2.0)
        return RadiusSpec("uniform", self.size_min / 2.0, self.size_max / 2.0)

    @property
    def label(self) -> str:
        """Short name used in tables and packing file names."""
        return f"table2-{self.specimen}"


#: Table 2 of Qu et al. (2019), as printed: specimen, size range (m, diameters), d50 (m), C_u.
TABLE2 = (
    Specimen(1, 0.18, 0.18, 0.18, 1.00),
    Specimen(2, 0.16, 0.20, 0.18, 1.12),
    Specimen(3, 0.14, 0.22, 0.18, 1.27),
    Specimen(4, 0.12, 0.24, 0.18, 1.45),
    Specimen(5, 0.10, 0.26, 0.18, 1.69),
    Specimen(6, 0.08, 0.28, 0.18, 2.00),
    Specimen(7, 0.06, 0.30, 0.18, 2.43),
    Specimen(8, 0.04, 0.32, 0.18, 3.06),
)


def specimen(number: int) -> Specimen:
    """Row ``number`` (1-8) of Table 2."""
    for s in TABLE2:
        if s.specimen == number:
            return s
    raise UsageError(f"specimen = {number!r} is not in Table 2; valid: 1 to {len(TABLE2)}")


def uniformity(diameters: np.ndarray) -> dict:
    """``{"d10", "d40", "d50", "d60", "cu_d60_d10", "cu_d60_d40"}`` of a sample of diameters (by number), m."""
    d = np.asarray(diameters, float)
    if d.ndim != 1 or d.size < 2 or not np.all(d > 0):
        raise UsageError(f"diameters must be a 1-D array of at least 2 positive sizes, got shape {d.shape}")
    d10, d40, d50, d60 = np.quantile(d, [0.1, 0.4, 0.5, 0.6])
    return {"d10": float(d10), "d40": float(d40), "d50": float(d50), "d60": float(d60),
            "cu_d60_d10": float(d60 / d10), "cu_d60_d40": float(d60 / d40)}


def distribution_uniformity(s: Specimen) -> dict:
    """The same figures for the exact distribution of specimen ``s`` (no sampling)."""
    d10, d40, d50, d60 = (float(v) for v in s.quantile([0.1, 0.4, 0.5, 0.6]))
    return {"d10": d10, "d40": d40, "d50": d50, "d60": d60, "cu_d60_d10": d60 / d10, "cu_d60_d40": d60 / d40}
