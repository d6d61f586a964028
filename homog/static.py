"""Static (uniform-stress, Reuss-type) solution of Chang et al. (1995) for equal spheres, derived.

A uniform stress gives each contact the force ``f = V sigma A^-1 l`` (``A = sum l l^T``, the
fabric tensor); contact displacements ``f_n/Kn n + f_s/Ks`` give the best-fit strain
``eps = (sum delta l^T) A^-1``. For isotropic directions (:func:`homog.derivation.static_lame`),
with ``c = N_c r^2 / S`` (2D) or ``N_c r^2 / V`` (3D):

=====  ======================================  ======================================
dim    lambda                                  mu
=====  ======================================  ======================================
2D     c Kn (Kn - Ks) / (Kn + Ks)              2 c Kn Ks / (Kn + Ks)
3D     4 c Kn (Kn - Ks) / (3 (3Kn + 2Ks))      10 c Kn Ks / (3 (3Kn + 2Ks))
=====  ======================================  ======================================

The bulk modulus is the kinematic one (2D ``lam + mu = c Kn``, 3D ``K = 4 c Kn / 9``) and the
shear modulus is lower (harmonic against arithmetic mean). Closed forms:

* 3D: ``E = 20 c Kn Ks / (3 (2Kn + 3Ks))``, ``nu = (Kn - Ks)/(2Kn + 3Ks)``;
  ``Kn = 3E / (4c (1 - 2nu))``, ``Ks = 3E / (4c (1 + 3nu))``.
* 2D intrinsic: ``E2 = 8 c Kn Ks / (Kn + 3Ks)``, ``nu2 = (Kn - Ks)/(Kn + 3Ks)``;
  ``Kn = E / (2c (1 - nu))``, ``Ks = E / (2c (1 + 3nu))``.
* 2D plane-strain: ``E = 2 c Kn Ks (3Kn + Ks)/(Kn + Ks)^2``, ``nu = (Kn - Ks)/(2 (Kn + Ks))``;
  ``Kn = E / (2c (1 + nu)(1 - 2nu))``, ``Ks = E / (2c (1 + nu)(1 + 2nu))``.
* 2D paper: ``E = E2``, nu from Eq. 27; inverse through ``nu2 = nu sqrt(2/(1 - nu))``.

The paper has no printed static closed form (it cites the solution in its Figs. 6-7).
Admissible target nu (``Ks`` in ``(0, inf)``): 3D ``(-1/3, 1/2)``, intrinsic ``(-1/3, 1)``,
plane-strain ``(-1/2, 1/2)``, paper ``[0, 1/2)``.
"""

from __future__ import annotations

from . import _solution
from ._solution import NuRange, Solution


def _lame_c(kn, ks, c, dim):
    if dim == 2:
        return c * kn * (kn - ks) / (kn + ks), 2.0 * c * kn * ks / (kn + ks)
    return 4.0 * c * kn * (kn - ks) / (3.0 * (3.0 * kn + 2.0 * ks)), 10.0 * c * kn * ks / (3.0 * (3.0 * kn + 2.0 * ks))


def _stiffness_c(lam, mu, c, dim):
    if dim == 2:
        return (lam + mu) / c, mu * (lam + mu) / (c * (2.0 * lam + mu))
    return 3.0 * (3.0 * lam + 2.0 * mu) / (4.0 * c), 3.0 * mu * (3.0 * lam + 2.0 * mu) / (2.0 * c * (5.0 * lam + 2.0 * mu))


_WHY = "E would vanish at the top (Ks = 0) and Ks would be negative beyond it"
SOLUTION = Solution(
    name="static",
    lame_c=_lame_c,
    stiffness_c=_stiffness_c,
    ranges={
        (3, "3d"): NuRange(-1.0 / 3.0, 0.5, False, False, _WHY),
        (2, "intrinsic"): NuRange(-1.0 / 3.0, 1.0, False, False, _WHY),
        (2, "plane-strain"): NuRange(-0.5, 0.5, False, False, _WHY),
        (2, "paper"): NuRange(0.0, 0.5, True, False, "the paper's Eq. 27 reading gives nu in [0, 1/2)"),
    },
    ks_may_be_zero=False,
)


def lame(kn, ks, radius, contact_density, dim: int):
    """Lame constants ``(lam, mu)`` of the static solution, Pa (see module docstring).

    Parameters
    ----------
    kn, ks : float or ndarray
        Normal and tangential contact stiffness (both > 0; the static solution needs Ks > 0), N/m.
    radius : float or ndarray
        Particle radius r, m (branch length 2r).
    contact_density : float or ndarray
        ``N_c / S`` (2D) or ``N_c / V`` (3D).
    dim : {2, 3}
    """
    return _solution.lame(SOLUTION, kn, ks, radius, contact_density, dim)


def elastic(kn, ks, radius, contact_density, dim: int, convention: str = "paper"):
    """``(E, nu)`` of the static solution; 2D in ``convention``, 3D ignores it."""
    return _solution.elastic(SOLUTION, kn, ks, radius, contact_density, dim, convention)


def invert(E, nu, radius, contact_density, dim: int, convention: str = "paper"):
    """``(kn, ks)`` giving ``(E, nu)`` in the static solution, N/m; raises OutOfRangeError outside :func:`nu_range`."""
    return _solution.invert(SOLUTION, E, nu, radius, contact_density, dim, convention)


def nu_range(dim: int, convention: str = "paper") -> NuRange:
    """Admissible target nu ``(lo, hi)`` for ``Ks`` in ``(0, inf)`` (flags say which ends are closed)."""
    return _solution.nu_range(SOLUTION, dim, convention)
