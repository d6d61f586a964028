"""The vertical stiffness component of one packing, five ways (Figs. 6-8 of Qu et al. 2019).

The paper compares ``C2222`` (2D) / ``C3333`` (3D) -- the component along the loading axis
(axis ``dim - 1``) -- of the equivalent stiffness tensor from:

* **DEM**: the loading slope of the *fixed-lateral* test (Eq. 25's left side). With the lateral
  walls fixed the only strain is the axial one, so ``dsigma_axial / deps_axial = C_axial,axial``
  for any anisotropy: it is a *constrained* (oedometric) modulus, not a Young's modulus.
  Measured through the simulator interface (``sim.run_test(packing, "fixed_lateral", params)``).
* **linear**: the same test from the exact small-strain engine (one sparse solve of the same
  packing), a cheap reference for the DEM column.
* **generalised kinematic** (Eq. 13): :func:`homog.generalised.stiffness_tensor` over the
  packing's own contacts (branch vectors from :func:`simulators.contacts.contacts_from_geometry`).
* **generalised static** (uniform stress, Chang et al. 1995): :func:`homog.generalised.static_stiffness_tensor`.
* **simplified kinematic** (Eq. 21, derived) and **static** closed forms: ``lam + 2 mu`` of
  :func:`homog.kinematic.lame` and :func:`homog.static.lame` with the packing's contact density
  ``N_c / S`` or ``N_c / V`` and the particle radius (the median radius ``d50 / 2`` for a
  polydisperse packing, Section 3.3). For an isotropic tensor (Eq. 14) ``C_2222 = lam + 2 mu``.

All values in Pa (2D: per unit thickness).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from homog import generalised, kinematic, static
from homog.errors import HomogError

#: Columns of :func:`analytical_vertical`.
ANALYTICAL = ("C_kin_gen", "C_static_gen", "C_kin", "C_static")


def vertical(C: np.ndarray) -> float:
    """``C[a, a, a, a]`` with ``a = dim - 1`` (the loading axis), Pa; ``C`` of shape (d, d, d, d)."""
    C = np.asarray(C, float)
    a = C.shape[0] - 1
    return float(C[a, a, a, a])


def analytical_vertical(branch: np.ndarray, volume: float, kn: float, ks: float, radius: float,
                        contact_density: float) -> dict:
    """The four analytical vertical components of one packing, Pa.

    Parameters
    ----------
    branch : ndarray, shape (M, d)
        Branch vectors of the force-carrying particle-particle contacts, m.
    volume : float
        S (2D, m^2) or V (3D, m^3) of the specimen.
    kn, ks : float
        Contact stiffnesses, N/m.
    radius : float
        Radius used in the closed forms (the median radius for polydisperse packings), m.
    contact_density : float
        ``N_c / S`` (1/m^2) or ``N_c / V`` (1/m^3).

    Returns
    -------
    dict
        ``C_kin_gen`` (Eq. 13), ``C_static_gen`` (NaN if ``ks == 0`` or the fabric tensor is
        singular), ``C_kin`` (Eq. 21, derived: ``lam + 2 mu``), ``C_static`` (``lam + 2 mu``; NaN if
        ``ks == 0``).
    """
    b = np.asarray(branch, float)
    dim = b.shape[1]
    out = {"C_kin_gen": vertical(generalised.stiffness_tensor(b, kn, ks, volume))}
    lam, mu = kinematic.lame(kn, ks, radius, contact_density, dim)
    out["C_kin"] = float(lam + 2.0 * mu)
    out["C_static_gen"] = out["C_static"] = math.nan
    if ks > 0:  # the static solution needs Ks > 0
        try:
            out["C_static_gen"] = vertical(generalised.static_stiffness_tensor(b, kn, ks, volume))
        except HomogError:  # the fabric tensor is singular (contacts do not span every direction)
            pass
        lam, mu = static.lame(kn, ks, radius, contact_density, dim)
        out["C_static"] = float(lam + 2.0 * mu)
    return out


def branch_ratio(branch: np.ndarray, radius: float) -> float:
    """``<L^2> / (2 r)^2``: mean squared branch length over the closed forms' ``(2r)^2`` (-).

    For an isotropic fabric ``C_kin / C_kin_gen`` is its reciprocal, so it measures how much
    taking ``r = d50 / 2`` underestimates a polydisperse packing (Section 3.3).
    """
    b = np.asarray(branch, float)
    return float(np.mean(np.einsum("ki,ki->k", b, b)) / (2.0 * radius) ** 2)


@dataclass(frozen=True)
class PointJob:
    """One point of a stiffness study (runs in a worker).

    Attributes
    ----------
    ident : tuple of (str, value) pairs
        The key columns of the point, copied into its row.
    packing_path : str
        Cached packing (:mod:`.packings`).
    simulator : str
        Simulator of the DEM column.
    kn, ks : float
        Test stiffnesses, N/m.
    friction, damping, strain : float
        Test friction (the paper: 1.0), local damping, axial strain of the test.
    radius : float
        Radius of the closed forms, m.
    linear : bool
        Also run the exact linear engine.
    """

    ident: tuple
    packing_path: str
    simulator: str
    kn: float
    ks: float
    friction: float
    damping: float
    strain: float
    radius: float
    linear: bool = True


def stiffness_point(job: PointJob) -> dict:
    """Measure one point: packing statistics and the six vertical components, Pa."""
    from simulators.contacts import contacts_from_geometry, packing_stats
    from simulators.registry import get_simulator
    from simulators.spec import TestParams

    from .packings import load
    from .psd import uniformity

    t0 = time.perf_counter()
    packing = load(job.packing_path)
    contacts = contacts_from_geometry(packing)
    st = packing_stats(packing, contacts)
    live = contacts.normal_force > 0
    row = dict(job.ident)
    u = uniformity(2.0 * packing.radii)
    row.update(porosity=st.porosity, coordination=st.coordination, contact_density=st.contact_density,
               n_contacts=st.n_contacts, rattlers=st.n_rattlers, radius=job.radius,
               cu_d60_d10=u["cu_d60_d10"], cu_d60_d40=u["cu_d60_d40"],
               l2_ratio=branch_ratio(contacts.branch[live], job.radius))
    row.update(analytical_vertical(contacts.branch[live], st.volume, job.kn, job.ks, job.radius,
                                   st.contact_density))
    params = TestParams(kn=job.kn, ks=job.ks, friction=job.friction, damping=job.damping, strain=job.strain)
    dem = get_simulator(job.simulator).run_test(packing, "fixed_lateral", params)
    row.update(C_dem=dem.slope, dem_steps=dem.steps)
    row["C_linear"] = math.nan
    if job.linear:
        if job.simulator == "linear":
            row["C_linear"] = dem.slope
        else:
            row["C_linear"] = get_simulator("linear").run_test(packing, "fixed_lateral", params).slope
    row["seconds"] = time.perf_counter() - t0
    return row
