"""Contact lists and packing statistics (Eqs. 31-32 of Qu et al. 2019).

A :class:`ContactList` is what homogenisation needs from a packing: the branch vectors
``l = x_j - x_i`` of the force-carrying particle-particle contacts and their forces. Engines
report one with every test; :func:`contacts_from_geometry` rebuilds one from overlaps alone
(normal forces ``Kn * overlap``, shear forces from the stored history), so any saved or imported
packing has one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .packing import Packing


@dataclass(frozen=True)
class ContactList:
    """Force-carrying particle-particle contacts.

    Attributes
    ----------
    i, j : ndarray of int64, shape (M,)
        Particle indices, ``i < j``.
    branch : ndarray, shape (M, dim)
        Branch vectors ``x_j - x_i``, m.
    normal_force : ndarray, shape (M,)
        Normal contact force magnitude (compression positive), N.
    shear_force : ndarray, shape (M, dim)
        Tangential contact force on ``j`` (global frame), N.
    """

    i: np.ndarray
    j: np.ndarray
    branch: np.ndarray
    normal_force: np.ndarray
    shear_force: np.ndarray

    @property
    def n(self) -> int:
        """Number of contacts M."""
        return int(self.i.shape[0])

    @property
    def normals(self) -> np.ndarray:
        """Unit contact normals ``branch / |branch|``, shape (M, dim)."""
        return self.branch / np.linalg.norm(self.branch, axis=1, keepdims=True)


@dataclass(frozen=True)
class PackingStats:
    """Packing parameters the analytical solutions need.

    Attributes
    ----------
    n_particles : int
        N_p.
    n_contacts : int
        N_c, force-carrying particle-particle contacts.
    coordination : float
        Mean coordination number ``2 N_c / N_p`` (Eq. 31).
    porosity : float
        phi (Eq. 32).
    volume : float
        S (2D, m^2 per unit thickness) or V (3D, m^3).
    contact_density : float
        ``N_c / S`` or ``N_c / V``, 1/m^2 or 1/m^3.
    n_rattlers : int
        Particles with no force-carrying contact (walls included).
    """

    n_particles: int
    n_contacts: int
    coordination: float
    porosity: float
    volume: float
    contact_density: float
    n_rattlers: int

    def as_dict(self) -> dict:
        """JSON-ready dict."""
        return {k: (float(v) if isinstance(v, float) else int(v)) for k, v in self.__dict__.items()}


def overlapping_pairs(positions: np.ndarray, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All pairs ``i < j`` whose discs/spheres overlap (strictly), by cKDTree.

    Returns
    -------
    i, j : ndarray of int64, shape (M,)
    """
    if len(radii) < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    tree = cKDTree(positions)
    pairs = tree.query_pairs(2.0 * float(radii.max()), output_type="ndarray").astype(np.int64)
    if len(pairs) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    d = np.linalg.norm(positions[pairs[:, 1]] - positions[pairs[:, 0]], axis=1)
    keep = d < radii[pairs[:, 0]] + radii[pairs[:, 1]]
    p = pairs[keep]
    order = np.lexsort((p[:, 1], p[:, 0]))
    return p[order, 0], p[order, 1]


def wall_overlaps(packing: Packing) -> np.ndarray:
    """Overlap of every particle with every wall, m, shape (N, 2*dim); <= 0 means no contact."""
    return box_overlaps(packing.positions, packing.radii, packing.box)


def box_overlaps(x: np.ndarray, r: np.ndarray, box: np.ndarray) -> np.ndarray:
    """:func:`wall_overlaps` of positions ``x`` (N, dim), radii ``r`` (N,) and walls ``box``
    (dim, 2), all m: column ``2a + s`` is the overlap with wall ``s`` (0 lo, 1 hi) of axis ``a``."""
    dim = x.shape[1]
    out = np.empty((len(r), 2 * dim))
    for a in range(dim):
        out[:, 2 * a] = r - (x[:, a] - box[a, 0])
        out[:, 2 * a + 1] = r - (box[a, 1] - x[:, a])
    return out


def contacts_from_geometry(packing: Packing) -> ContactList:
    """Rebuild the force-carrying contacts of ``packing`` from its overlaps and shear history."""
    i, j = overlapping_pairs(packing.positions, packing.radii)
    branch = packing.positions[j] - packing.positions[i]
    dist = np.linalg.norm(branch, axis=1)
    fn = packing.material.kn * (packing.radii[i] + packing.radii[j] - dist)
    shear = np.zeros_like(branch)
    pairs = packing.contact_pairs
    if len(pairs) and len(i):
        key_hist = {(int(a), int(b)): k for k, (a, b) in enumerate(pairs) if b >= 0}
        for m, (a, b) in enumerate(zip(i.tolist(), j.tolist())):
            k = key_hist.get((a, b))
            if k is not None:
                shear[m] = packing.contact_shear[k]
    return ContactList(i=i, j=j, branch=branch, normal_force=fn, shear_force=shear)


def packing_stats(packing: Packing, contacts: ContactList | None = None) -> PackingStats:
    """Statistics of ``packing``; ``contacts`` defaults to :func:`contacts_from_geometry`."""
    c = contacts_from_geometry(packing) if contacts is None else contacts
    nc = int(np.count_nonzero(c.normal_force > 0))
    touched = np.zeros(packing.n, bool)
    touched[c.i[c.normal_force > 0]] = True
    touched[c.j[c.normal_force > 0]] = True
    touched |= np.any(wall_overlaps(packing) > 0, axis=1)
    vol = packing.volume
    return PackingStats(
        n_particles=packing.n,
        n_contacts=nc,
        coordination=2.0 * nc / max(packing.n, 1),
        porosity=packing.porosity,
        volume=vol,
        contact_density=nc / vol,
        n_rattlers=int(packing.n - touched.sum()),
    )
