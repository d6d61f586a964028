"""Simplified kinematic (Voigt, uniform-strain) solution: Eqs. 21-23 and 29-30 of Qu et al. (2019), derived.

Every contact of an equal-sphere packing (branch length ``L = 2r``) follows the uniform strain;
averaging Eq. 13 over isotropic directions (Eqs. 18-20) gives the isotropic tensor Eq. 14 with,
for ``c = N_c r^2 / S`` (2D) or ``c = N_c r^2 / V`` (3D),

=====  ==========================  ================================
dim    lambda                      mu
=====  ==========================  ================================
2D     c (Kn - Ks) / 2             c (Kn + Ks) / 2
3D     4 c (Kn - Ks) / 15          2 c (2 Kn + 3 Ks) / 15
=====  ==========================  ================================

(:func:`homog.derivation.kinematic_lame`). The 3D row is the printed Eq. 21; the printed 2D row
``c (Kn - Ks)/4`` and ``c (5 Kn + 3 Ks)/8`` does not follow from Eq. 19, and neither do the
printed 2D Eqs. 22-23 and 29 (:func:`homog.compare.comparison_table`). Closed forms:

* 3D: ``E = 4 c Kn (2Kn + 3Ks) / (3 (4Kn + Ks))``, ``nu = (Kn - Ks)/(4Kn + Ks)`` (Eqs. 22-23);
  ``Kn = 3E / (4c (1 - 2nu))``, ``Ks = 3E (1 - 4nu) / (4c (1 + nu)(1 - 2nu))`` (Eq. 30).
* 2D intrinsic: ``E2 = 4 c Kn (Kn + Ks)/(3Kn + Ks)``, ``nu2 = (Kn - Ks)/(3Kn + Ks)``;
  ``Kn = E / (2c (1 - nu))``, ``Ks = E (1 - 3nu) / (2c (1 - nu^2))``.
* 2D plane-strain: ``E = c (Kn + Ks)(5Kn - Ks)/(4Kn)``, ``nu = (Kn - Ks)/(4Kn)``;
  ``Kn = E / (2c (1 + nu)(1 - 2nu))``, ``Ks = E (1 - 4nu) / (2c (1 + nu)(1 - 2nu))``.
* 2D paper: ``E = E2`` and nu from Eq. 27; the inverse uses ``nu2 = nu sqrt(2/(1 - nu))``
  (the non-negative root) in the intrinsic inverse.

Admissible target nu (``Ks >= 0``): 3D ``(-1, 1/4]``, intrinsic ``(-1, 1/3]``, plane-strain
``(-1, 1/4]``, paper ``[0, (sqrt(73) - 1)/36 = 0.20956]``.
"""

from __future__ import annotations

import math

from . import _solution
from ._solution import NuRange, Solution

NU_MAX_PAPER = (math.sqrt(73.0) - 1.0) / 36.0


def _lame_c(kn, ks, c, dim):
    if dim == 2:
        return c * (kn - ks) / 2.0, c * (kn + ks) / 2.0
    return 4.0 * c * (kn - ks) / 15.0, 2.0 * c * (2.0 * kn + 3.0 * ks) / 15.0


def _stiffness_c(lam, mu, c, dim):
    if dim == 2:
        return (lam + mu) / c, (mu - lam) / c
    return 3.0 * (3.0 * lam + 2.0 * mu) / (4.0 * c), 3.0 * (mu - lam) / (2.0 * c)


_WHY = "Ks would be negative above it"
SOLUTION = Solution(
    name="kinematic",
    lame_c=_lame_c,
    stiffness_c=_stiffness_c,
    ranges={
        (3, "3d"): NuRange(-1.0, 0.25, False, True, _WHY),
        (2, "intrinsic"): NuRange(-1.0, 1.0 / 3.0, False, True, _WHY),
        (2, "plane-strain"): NuRange(-1.0, 0.25, False, True, _WHY),
        (2, "paper"): NuRange(0.0, NU_MAX_PAPER, True, True,
                              "the paper's Eq. 27 reading gives nu >= 0; above the top Ks would be negative on the "
                              "Ks <= Kn branch"),
    },
    ks_may_be_zero=True,
    plane_strain_max_ratio=5.0,
)


def lame(kn, ks, radius, contact_density, dim: int):
    """Lame constants ``(lam, mu)`` of the simplified kinematic solution (Eq. 21, derived), Pa.

    Parameters
    ----------
    kn, ks : float or ndarray
        Normal (> 0) and tangential (>= 0) contact stiffness, N/m.
    radius : float or ndarray
        Particle radius r, m (branch length 2r).
    contact_density : float or ndarray
        ``N_c / S`` (2D, 1/m^2) or ``N_c / V`` (3D, 1/m^3); see :func:`homog.packing_rel.contact_density`.
    dim : {2, 3}

    Returns
    -------
    lam, mu : float or ndarray
        Broadcast shape of the inputs; 2D values per unit thickness.
    """
    return _solution.lame(SOLUTION, kn, ks, radius, contact_density, dim)


def elastic(kn, ks, radius, contact_density, dim: int, convention: str = "paper"):
    """``(E, nu)`` of the simplified kinematic solution (Eqs. 22-23, derived).

    2D values are in ``convention`` ("paper", "intrinsic" or "plane-strain"); 3D ignores it.
    Raises :class:`~homog.errors.OutOfRangeError` for bad inputs, and for ``ks/kn >= 5`` in
    the plane-strain convention (no 3D solid has those in-plane constants).
    """
    return _solution.elastic(SOLUTION, kn, ks, radius, contact_density, dim, convention)


def invert(E, nu, radius, contact_density, dim: int, convention: str = "paper"):
    """``(kn, ks)`` giving the target ``(E, nu)`` in the kinematic solution (Eqs. 29-30, derived), N/m.

    Raises
    ------
    OutOfRangeError
        ``E <= 0``, non-positive radius or contact density, NaN, or ``nu`` outside
        :func:`nu_range` (e.g. ``nu > 1/4`` in 3D, where Ks would be negative).
    """
    return _solution.invert(SOLUTION, E, nu, radius, contact_density, dim, convention)


def nu_range(dim: int, convention: str = "paper") -> NuRange:
    """Admissible target nu ``(lo, hi)`` for ``Ks`` in ``[0, inf)`` (flags say which ends are closed)."""
    return _solution.nu_range(SOLUTION, dim, convention)
