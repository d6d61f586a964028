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

from .errors import SetupError
from .packing import Packing
from .resources import check_pair_memory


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

    Raises
    ------
    SetupError
        The pairs within the search radius would not fit in memory
        (:func:`simulators.resources.check_pair_memory`).
    """
    if len(radii) < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    tree = cKDTree(positions)
    cutoff = 2.0 * float(radii.max())
    check_pair_memory(tree, cutoff, "the overlap search")
    pairs = tree.query_pairs(cutoff, output_type="ndarray").astype(np.int64)
    if len(pairs) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    d = np.linalg.norm(positions[pairs[:, 1]] - positions[pairs[:, 0]], axis=1)
    keep = d < radii[pairs[:, 0]] + radii[pairs[:, 1]]
    p = pairs[keep]
    order = np.lexsort((p[:, 1], p[:, 0]))
    return p[order, 0], p[order, 1]


#: Centres closer than this fraction of the larger radius coincide: such a pair has no contact
#: normal to speak of (exactly coincident ones have none, and the engines' equations become
#: singular), so a file holding one is not a packing. Far below any real overlap (a DEM overlap
#: is a few percent of a radius) and any rounding of a written file (17 digits).
MIN_CENTRE_SEPARATION = 1e-6


def coincident_centres(positions: np.ndarray, radii: np.ndarray, tree: cKDTree | None = None
                       ) -> tuple[int, int, float] | None:
    """The first pair of (nearly) coincident particles, or None.

    A pair ``(i, j)`` is reported when ``|x_j - x_i| < MIN_CENTRE_SEPARATION * r_i`` (the larger
    particle's radius decides: it is checked against its nearest neighbour). Exact duplicates are
    found by sorting, the rest by a nearest-neighbour query (two neighbours per particle), so the
    memory stays O(N) even for a million identical points, where a pair search would not.

    Parameters
    ----------
    positions : ndarray, shape (N, dim)
        Finite centres, m.
    radii : ndarray, shape (N,)
        Positive radii, m.
    tree : cKDTree, optional
        A tree of ``positions`` already built.

    Returns
    -------
    (i, j, distance) or None
        ``i < j`` and their centre distance, m.
    """
    x = np.asarray(positions, np.float64)
    r = np.asarray(radii, np.float64)
    n = len(r)
    if n < 2:
        return None
    order = np.lexsort(x.T[::-1])
    same = np.all(x[order[1:]] == x[order[:-1]], axis=1)
    if same.any():
        k = int(np.argmax(same))
        a, b = sorted((int(order[k]), int(order[k + 1])))
        return a, b, 0.0
    dist, idx = (cKDTree(x) if tree is None else tree).query(x, k=2)
    close = dist[:, 1] < MIN_CENTRE_SEPARATION * r
    if not close.any():
        return None
    k = int(np.argmax(close))
    a, b = sorted((k, int(idx[k, 1])))
    return a, b, float(dist[k, 1])


def check_centres_apart(positions: np.ndarray, radii: np.ndarray, where: str = "the packing") -> None:
    """The geometry every engine needs before it starts: no coincident centres
    (:func:`coincident_centres`), and the neighbour pairs within twice the largest radius fit in
    memory (:func:`simulators.resources.check_pair_memory`; a contact search lists them).

    Raises
    ------
    SetupError
        Naming both particles, or the pair count and the memory it needs.
    """
    x = np.asarray(positions, np.float64)
    r = np.asarray(radii, np.float64)
    if len(r) < 2:
        return
    order = np.lexsort(x.T[::-1])
    if np.any(np.all(x[order[1:]] == x[order[:-1]], axis=1)):  # before a tree: duplicates make it slow
        hit = coincident_centres(x, r)
    else:
        tree = cKDTree(x)
        hit = coincident_centres(x, r, tree)
        if hit is None:
            check_pair_memory(tree, 2.0 * float(r.max()), f"{where}: the contact search")
    if hit is not None:
        i, j, d = hit
        raise SetupError(f"{where}: particles {i} and {j} have {'the same centre' if d == 0 else f'centres {d:.3g} m apart'}"
                         f" (radii {float(r[i]):.6g}, {float(r[j]):.6g} m): coincident or nearly coincident "
                         f"particles (centres closer than {MIN_CENTRE_SEPARATION:g} times the larger radius) are not a packing")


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
