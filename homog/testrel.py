"""Test relations, Eqs. 24-27 of Qu et al. (2019): from the two small-strain slopes to E and nu.

Two tests of the same specimen: (c) constant lateral confining stress and (f) fixed lateral
walls, both loaded axially. Their slopes ``(dsigma/deps)_c`` and ``(dsigma/deps)_f`` are

* 3D: ``E`` (Eq. 24) and ``E (1 - nu) / ((1 + nu)(1 - 2 nu))`` (Eq. 25, the constrained
  modulus), so ``n = slope_f / slope_c`` (Eq. 26) gives ``nu`` by Eq. 27.
* 2D: ``E2`` and ``lam2 + 2 mu2 = E2 / (1 - nu2**2)``, so ``n = 1 / (1 - nu2**2)`` and
  ``|nu2| = sqrt(1 - 1/n)``. The paper applies the 3D Eq. 27 here instead; that is the
  ``paper`` convention (see :mod:`homog.conventions`).

The constant-confinement test also gives ``nu`` directly from its lateral strain,
``-deps_lat / deps_ax`` (``nu2`` in 2D, ``nu`` in 3D), which is well conditioned where Eq. 27
is not (``n`` close to 1, small ``nu``).
"""

from __future__ import annotations

import numpy as np

from .conventions import check_convention, from_intrinsic, poisson_eq27, ratio_from_poisson_3d, to_intrinsic
from .errors import require_positive


def elastic_from_slopes(slope_constant, slope_fixed, dim: int, convention: str = "paper"):
    """E and nu from the two slopes (Eqs. 24-27, 2D read in ``convention``).

    Parameters
    ----------
    slope_constant, slope_fixed : float or ndarray
        ``(dsigma/deps)`` of the constant-confinement and fixed-lateral tests, Pa.
    dim : {2, 3}
    convention : str
        2D convention; ignored (must be default or "3d") in 3D.

    Returns
    -------
    E, nu : float or ndarray
        NaN ``nu`` where ``n < 1`` (no real solution).
    """
    conv = check_convention(convention, dim)
    sc = require_positive("slope_constant", slope_constant)
    sf = require_positive("slope_fixed", slope_fixed)
    n = sf / sc
    if conv == "3d":
        return _s(sc), _s(poisson_eq27(n))
    with np.errstate(invalid="ignore"):
        nu2 = np.where(n >= 1.0, np.sqrt(np.clip(1.0 - 1.0 / n, 0.0, None)), np.nan)
    return from_intrinsic(sc, nu2, conv)


def elastic_from_lateral(slope_constant, lateral_ratio, dim: int, convention: str = "paper"):
    """E and nu from the constant-confinement test alone.

    Parameters
    ----------
    slope_constant : float or ndarray
        ``(dsigma/deps)_c``, Pa.
    lateral_ratio : float or ndarray
        ``-deps_lateral / deps_axial`` in that test (mean over lateral axes in 3D).
    """
    conv = check_convention(convention, dim)
    sc = require_positive("slope_constant", slope_constant)
    lr = np.asarray(lateral_ratio, dtype=float)
    if conv == "3d":
        return _s(sc), _s(lr)
    return from_intrinsic(sc, lr, conv)


def slopes_from_elastic(E, nu, dim: int, convention: str = "paper"):
    """Inverse of :func:`elastic_from_slopes`: the two slopes an isotropic specimen gives, Pa."""
    conv = check_convention(convention, dim)
    if conv == "3d":
        E = require_positive("E", E)
        return _s(E), _s(E * ratio_from_poisson_3d(nu))
    E2, nu2 = to_intrinsic(E, nu, conv)
    return _s(E2), _s(np.asarray(E2) / (1.0 - np.asarray(nu2) ** 2))


def _s(x):
    x = np.asarray(x)
    return float(x) if x.ndim == 0 else x
