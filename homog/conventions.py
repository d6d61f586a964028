"""The three readings of a 2D specimen's "E" and "nu", and the maps between them.

A 2D assembly of discs is, at small strain, a 2D elastic solid with Lame constants
``lam2, mu2`` (per unit thickness). Its own (``intrinsic``) constants are

    E2 = 4 mu2 (lam2 + mu2) / (lam2 + 2 mu2),   nu2 = lam2 / (lam2 + 2 mu2),

which is what a biaxial test with constant lateral stress measures: slope ``E2`` and lateral
strain ratio ``nu2``. Two other readings are in use:

``plane-strain``
    the 3D constants ``E, nu`` of a body in plane strain whose in-plane response is the 2D one:
    ``E2 = E / (1 - nu**2)``, ``nu2 = nu / (1 - nu)``, i.e. ``nu = nu2 / (1 + nu2)``,
    ``E = E2 (1 - nu**2)``.
``paper``
    what Qu et al. (2019) do: ``E = E2`` (Eq. 24) and ``nu`` from the 3D relation Eq. 27
    applied to the 2D slope ratio ``n = (lam2 + 2 mu2) / E2 = 1 / (1 - nu2**2)``. This
    reading loses the sign of ``nu2`` (``n >= 1`` always) and has ``nu`` in ``[0, 1/2)``.

Every 2D function of :mod:`homog` that returns or takes ``E, nu`` takes one of these names;
3D has one convention (the ordinary isotropic elastic constants), called ``"3d"`` here.
"""

from __future__ import annotations

import numpy as np

from .errors import ConventionError, require_open_interval, require_positive

CONVENTIONS_2D = ("paper", "intrinsic", "plane-strain")

#: Admissible Poisson's ratio range ``(lo, hi, lo_is_closed)`` of each convention.
NU_RANGE = {
    "intrinsic": (-1.0, 1.0, False),
    "plane-strain": (-1.0, 0.5, False),
    "paper": (0.0, 0.5, True),
    "3d": (-1.0, 0.5, False),
}


def check_convention(convention: str, dim: int = 2) -> str:
    """Return the canonical convention name for ``dim`` or raise :class:`ConventionError`."""
    if dim == 3:
        if convention not in (None, "3d", "paper", "intrinsic"):
            raise ConventionError(
                f"convention = {convention!r} has no meaning in 3D; 3D has one convention ('3d')")
        return "3d"
    if dim != 2:
        raise ConventionError(f"dim = {dim!r} is not supported; valid values are 2 and 3")
    if convention not in CONVENTIONS_2D:
        raise ConventionError(
            f"convention = {convention!r} is unknown; valid 2D conventions: {', '.join(CONVENTIONS_2D)}")
    return convention


def poisson_eq27(n):
    """Eq. 27: Poisson's ratio from the slope ratio ``n`` (Eq. 26) by the 3D relation Eq. 25.

    ``nu = ((1 - n) + sqrt(9 n^2 - 10 n + 1)) / (4 n)``, defined for ``n >= 1``
    (``9n^2 - 10n + 1 = (9n - 1)(n - 1)``); ``n < 1`` has no real root and gives NaN.
    """
    n = np.asarray(n, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        disc = 9.0 * n**2 - 10.0 * n + 1.0
        out = np.where(n >= 1.0, ((1.0 - n) + np.sqrt(np.where(disc > 0, disc, 0.0))) / (4.0 * n), np.nan)
    return out[()] if out.ndim == 0 else out


def ratio_from_poisson_3d(nu):
    """Inverse of Eq. 27: ``n = (1 - nu) / ((1 + nu)(1 - 2 nu))`` (Eq. 25 over Eq. 24)."""
    nu = np.asarray(nu, dtype=float)
    out = (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu))
    return out[()] if out.ndim == 0 else out


def from_intrinsic(E2, nu2, convention: str):
    """Map intrinsic 2D constants ``(E2, nu2)`` to ``(E, nu)`` in ``convention``.

    Parameters
    ----------
    E2 : float or ndarray
        2D Young's modulus, Pa (force per unit thickness per unit length).
    nu2 : float or ndarray
        2D Poisson's ratio, in (-1, 1).
    convention : {"paper", "intrinsic", "plane-strain"}
    """
    convention = check_convention(convention, 2)
    E2 = np.asarray(E2, dtype=float)
    nu2 = np.asarray(nu2, dtype=float)
    if convention == "intrinsic":
        E, nu = E2, nu2
    elif convention == "plane-strain":
        nu = nu2 / (1.0 + nu2)
        E = E2 * (1.0 - nu**2)
    else:  # paper: E from Eq. 24, nu from Eq. 27 with n = 1/(1 - nu2^2)
        E = E2
        # Eq. 27 at n = 1/(1 - nu2^2) is nu = |nu2| (sqrt(nu2^2 + 8) - |nu2|) / 4 (homog.derivation.
        # paper_nu_of_nu2); this form keeps full precision near nu2 = 0, where n - 1 ~ nu2^2 underflows.
        a = np.abs(nu2)
        nu = np.where(a < 1.0, a * (np.sqrt(a**2 + 8.0) - a) / 4.0, np.nan)
    return _scalar(E), _scalar(nu)


def to_intrinsic(E, nu, convention: str):
    """Map ``(E, nu)`` in ``convention`` to intrinsic 2D constants ``(E2, nu2)``.

    For ``paper`` the sign of ``nu2`` is not recoverable; the non-negative root is returned.

    Raises
    ------
    OutOfRangeError
        If ``E <= 0`` or ``nu`` is outside the convention's range (:data:`NU_RANGE`).
    """
    convention = check_convention(convention, 2)
    E = require_positive("E", E)
    lo, hi, closed = NU_RANGE[convention]
    nu = require_open_interval("nu", nu, lo, hi, closed_lo=closed, why=f"2D '{convention}' convention")
    if convention == "intrinsic":
        E2, nu2 = E, nu
    elif convention == "plane-strain":
        nu2 = nu / (1.0 - nu)
        E2 = E / (1.0 - nu**2)
    else:
        # nu2 = sqrt(1 - 1/n) with n = (1 - nu)/((1 + nu)(1 - 2 nu)) is nu sqrt(2/(1 - nu))
        # (homog.derivation.paper_nu2), written so that small nu keeps full precision
        E2, nu2 = E, nu * np.sqrt(2.0 / (1.0 - nu))
    return _scalar(E2), _scalar(nu2)


def lame_to_young(lam, mu, dim: int, convention: str | None = None):
    """``(E, nu)`` of an isotropic solid with Lame constants ``lam, mu`` (in ``convention`` for 2D).

    3D: ``E = mu (3 lam + 2 mu) / (lam + mu)``, ``nu = lam / (2 (lam + mu))``.
    2D: intrinsic ``E2 = 4 mu (lam + mu) / (lam + 2 mu)``, ``nu2 = lam / (lam + 2 mu)``, mapped
    by :func:`from_intrinsic`.
    """
    lam = np.asarray(lam, dtype=float)
    mu = np.asarray(mu, dtype=float)
    if dim == 3:
        check_convention(convention, 3)
        return _scalar(mu * (3 * lam + 2 * mu) / (lam + mu)), _scalar(lam / (2 * (lam + mu)))
    E2 = 4 * mu * (lam + mu) / (lam + 2 * mu)
    nu2 = lam / (lam + 2 * mu)
    return from_intrinsic(E2, nu2, convention)


def young_to_lame(E, nu, dim: int, convention: str | None = None):
    """Inverse of :func:`lame_to_young`: ``(lam, mu)`` from ``(E, nu)``."""
    if dim == 3:
        check_convention(convention, 3)
        E = require_positive("E", E)
        nu = require_open_interval("nu", nu, -1.0, 0.5, why="3D isotropic solid")
        return _scalar(E * nu / ((1 + nu) * (1 - 2 * nu))), _scalar(E / (2 * (1 + nu)))
    E2, nu2 = to_intrinsic(E, nu, convention)
    E2, nu2 = np.asarray(E2), np.asarray(nu2)
    mu = E2 / (2 * (1 + nu2))
    lam = E2 * nu2 / ((1 + nu2) * (1 - nu2))
    return _scalar(lam), _scalar(mu)


def _scalar(x):
    x = np.asarray(x)
    return float(x) if x.ndim == 0 else x
