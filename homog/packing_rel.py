"""Packing relations, Eqs. 31-34 of Qu et al. (2019): from coordination number and porosity to N_c/S or N_c/V.

* Eq. 31: coordination number ``Nbar_c = 2 N_c / N_p`` (each contact joins two particles).
* Eq. 32: porosity ``phi = S_v / S`` (2D) or ``V_v / V`` (3D), i.e. ``1 - solid / total``.
* Eq. 33: solid area ``N_p pi r^2`` (2D) or volume ``N_p 4/3 pi r^3`` (3D), equal particles.
* Eq. 34: ``S / N_c = 2 pi r^2 / ((1 - phi) Nbar_c)`` (2D), ``V / N_c = 8 pi r^3 / (3 (1 - phi) Nbar_c)``
  (3D); derived in :func:`homog.derivation.area_per_contact`. The contact density the closed
  forms take is its reciprocal.

The paper's "packing parameter" (its Fig. 10) is ``P = 1 / ((1 - phi) Nbar_c)``, so
``N_c / S = 1 / (2 pi r^2 P)`` and ``N_c / V = 3 / (8 pi r^3 P)``.
"""

from __future__ import annotations

import numpy as np

from ._solution import check_dim
from .errors import require_open_interval, require_positive


def coordination(n_contacts, n_particles):
    """Eq. 31: mean coordination number ``2 N_c / N_p`` (N_c >= 0 contacts, N_p > 0 particles)."""
    nc = require_positive("n_contacts", n_contacts, allow_zero=True)
    npart = require_positive("n_particles", n_particles)
    return _s(2.0 * nc / npart)


def porosity(solid, total):
    """Eq. 32: ``phi = 1 - solid / total`` with solid area/volume in ``[0, total]``."""
    solid = require_positive("solid", solid, allow_zero=True)
    total = require_positive("total", total)
    phi = 1.0 - solid / total
    require_open_interval("solid/total", solid / total, 0.0, 1.0 + 1e-12, closed_lo=True,
                          why="the solid cannot exceed the total")
    return _s(np.clip(phi, 0.0, 1.0))


def packing_parameter(porosity, coordination):
    """The paper's packing parameter ``1 / ((1 - phi) Nbar_c)`` (Fig. 10), dimensionless."""
    phi = require_open_interval("porosity", porosity, 0.0, 1.0, closed_lo=True)
    z = require_positive("coordination", coordination)
    return _s(1.0 / ((1.0 - phi) * z))


def contact_density(radius, porosity, coordination, dim: int):
    """Eq. 34 inverted: ``N_c / S`` (2D, 1/m^2) or ``N_c / V`` (3D, 1/m^3) of equal particles of ``radius`` (m)."""
    return contact_density_from_parameter(radius, packing_parameter(porosity, coordination), dim)


def contact_density_from_parameter(radius, packing_parameter, dim: int):
    """``N_c / S = 1 / (2 pi r^2 P)`` (2D) or ``N_c / V = 3 / (8 pi r^3 P)`` (3D), ``P`` the packing parameter."""
    check_dim(dim)
    r = require_positive("radius", radius)
    P = require_positive("packing_parameter", packing_parameter)
    if dim == 2:
        return _s(1.0 / (2.0 * np.pi * r**2 * P))
    return _s(3.0 / (8.0 * np.pi * r**3 * P))


def per_contact(radius, porosity, coordination, dim: int):
    """Eq. 34 as written: ``S / N_c`` (2D, m^2) or ``V / N_c`` (3D, m^3)."""
    return _s(1.0 / np.asarray(contact_density(radius, porosity, coordination, dim)))


def _s(x):
    x = np.asarray(x, dtype=float)
    return float(x) if x.ndim == 0 else x
