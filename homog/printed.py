"""The equations of Qu et al. (2019) entered exactly as printed, as sympy expressions.

Symbols are those of :mod:`homog._symbols`; ``rho`` is the contact density ``N_c / S`` (2D) or
``N_c / V`` (3D), so the printed ``N_c r^2 / V`` is ``rho r^2`` and ``S / N_c`` is ``1 / rho``.
Nothing here is used by the numpy formulas; :mod:`homog.compare` sets these against
:mod:`homog.derivation`.

Printed text (Section 2.3, 4.1, 4.2 of the paper):

* Eq. 13  ``C = (Kn - Ks)/V sum L^2 xi_i xi_j xi_m xi_n + Ks/V sum L^2 delta_in xi_j xi_m``
* Eq. 21  2D ``Nc r^2 (5Kn + 3Ks)/(8V) (d_in d_jm + d_im d_jn) + Nc r^2 (Kn - Ks)/(4V) d_ij d_mn``;
  3D ``2 Nc r^2 (2Kn + 3Ks)/(15V) (...) + 4 Nc r^2 (Kn - Ks)/(15V) d_ij d_mn``
* Eq. 22  2D ``E = 2 Nc r^2 Kn/V (5Kn + 3Ks)/(7Kn + Ks)``; 3D ``E = 4 Nc r^2 Kn/(3V) (2Kn + 3Ks)/(4Kn + Ks)``
* Eq. 23  2D ``nu = (Kn - Ks)/(7Kn + Ks)``; 3D ``nu = (Kn - Ks)/(4Kn + Ks)``
* Eq. 25  ``E (1 - nu)/((1 + nu)(1 - 2 nu)) = (dsigma/deps)_f``
* Eq. 27  ``nu = ((1 - n) + sqrt(9n^2 - 10n + 1)) / (4n)``
* Eq. 29  2D ``Kn = E S/(2 Nc r^2 (1 - 2nu))``, ``Ks = E S (1 - 7nu)/(2 Nc r^2 (1 - nu - 2nu^2))``
* Eq. 30  3D ``Kn = 3 E V/(4 Nc r^2 (1 - 2nu))``, ``Ks = 3 E V (1 - 4nu)/(4 Nc r^2 (1 - nu - 2nu^2))``
* Eq. 34  ``S/Nc = 2 pi r^2/((1 - phi) Nbar_c)``, ``V/Nc = 8 pi r^3/(3 (1 - phi) Nbar_c)``
"""

from __future__ import annotations

import sympy as sp

from ._symbols import E, Kn, Ks, Ncbar, n, nu, phi, r, rho

_c = rho * r**2   # N_c r^2 / V


def eq13_contact(dim: int) -> sp.Array:
    """Eq. 13 as printed for one contact of unit branch length (``L^2 / V`` factored out)."""
    from .derivation import direction_symbols

    xi = direction_symbols(dim)
    d = sp.KroneckerDelta
    return sp.Array([[[[(Kn - Ks) * xi[i] * xi[j] * xi[m] * xi[k] + Ks * d(i, k) * xi[j] * xi[m]
                        for k in range(dim)] for m in range(dim)] for j in range(dim)] for i in range(dim)])


def eq21_lame(dim: int) -> tuple[sp.Expr, sp.Expr]:
    """Eq. 21 as printed, read against Eq. 14: ``(lambda, mu)`` (coefficients of d_ij d_mn and of
    (d_in d_jm + d_im d_jn))."""
    if dim == 2:
        return _c * (Kn - Ks) / 4, _c * (5 * Kn + 3 * Ks) / 8
    return 4 * _c * (Kn - Ks) / 15, 2 * _c * (2 * Kn + 3 * Ks) / 15


def eq22_E(dim: int) -> sp.Expr:
    """Eq. 22 as printed."""
    if dim == 2:
        return 2 * _c * Kn * (5 * Kn + 3 * Ks) / (7 * Kn + Ks)
    return 4 * _c * Kn / 3 * (2 * Kn + 3 * Ks) / (4 * Kn + Ks)


def eq23_nu(dim: int) -> sp.Expr:
    """Eq. 23 as printed."""
    if dim == 2:
        return (Kn - Ks) / (7 * Kn + Ks)
    return (Kn - Ks) / (4 * Kn + Ks)


def eq25_slope_fixed() -> sp.Expr:
    """Eq. 25 as printed: the fixed-lateral slope of a solid with ``E, nu``."""
    return E * (1 - nu) / ((1 + nu) * (1 - 2 * nu))


def eq27_nu() -> sp.Expr:
    """Eq. 27 as printed."""
    return ((1 - n) + sp.sqrt(9 * n**2 - 10 * n + 1)) / (4 * n)


def eq29_30(dim: int) -> tuple[sp.Expr, sp.Expr]:
    """Eq. 29 (2D) or Eq. 30 (3D) as printed: ``(Kn, Ks)`` from ``(E, nu)``."""
    if dim == 2:
        return (E / (2 * _c * (1 - 2 * nu)),
                E * (1 - 7 * nu) / (2 * _c * (1 - nu - 2 * nu**2)))
    return (3 * E / (4 * _c * (1 - 2 * nu)),
            3 * E * (1 - 4 * nu) / (4 * _c * (1 - nu - 2 * nu**2)))


def eq34_per_contact(dim: int) -> sp.Expr:
    """Eq. 34 as printed: ``S / N_c`` (2D) or ``V / N_c`` (3D)."""
    if dim == 2:
        return 2 * sp.pi * r**2 / ((1 - phi) * Ncbar)
    return 8 * sp.pi * r**3 / (3 * (1 - phi) * Ncbar)
