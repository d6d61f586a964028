"""The contact network the small-strain problem sees, as plain data.

A network lists, for every force-carrying particle-particle contact ``c = (i, j)``, the branch
vector ``l = x_j - x_i`` (m; in a periodic cell the minimum image), the normal prestress
``fn = Kn0 * overlap`` (N, compression positive) of the packing, and for every particle-wall
contact its particle, wall ``w = 2 a + s`` and wall force (N). The contact point sits at
mid-overlap, so the lever arms are ``a_i = r_i - delta/2`` and ``a_j = r_j - delta/2``
(``a_i + a_j = |l|``, which makes a rigid rotation of a pair strain-free; the numba engine uses
the same arms).

Prestress and the test stiffnesses
----------------------------------
The forces are those of the packing, computed with the stiffnesses it was compacted with
(``packing.material``): they are what is in equilibrium with the walls' stress. For a test with
other stiffnesses or stress, the simulator first re-equilibrates the packing statically
(:mod:`.equilibrate`), so the network it builds has consistent forces. Without re-equilibration
(option ``reequilibrate=False``, or when it fails), the network keeps the packing's forces and
geometry, scaled by ``stress / packing.stress``. That is right only to first order in the
overlap change ``fn (1/Kn - 1/Kn0)``, and contacts that would close or open are missed. Measured
on a 200-disc packing: 7% off in E for ``Kn0 / 2``, 27% off for ``Kn0 / 7.7``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..contacts import contacts_from_geometry, wall_overlaps
from ..errors import SetupError, check_positive
from ..packing import Packing
from ..resources import check_pair_memory


@dataclass(frozen=True)
class ContactNetwork:
    """Contacts, prestress and boundary of a packing or periodic cell.

    Attributes
    ----------
    positions : ndarray, shape (N, dim)
        Particle centres, m.
    radii : ndarray, shape (N,)
        Radii, m.
    i, j : ndarray of int64, shape (M,)
        Particle-particle contacts.
    branch : ndarray, shape (M, dim)
        ``x_j - x_i`` (minimum image in a periodic cell), m.
    fn : ndarray, shape (M,)
        Normal prestress, N (>= 0).
    shear : ndarray, shape (M, dim)
        Stored tangential force on ``j`` (global frame), N; used only for the sliding check.
    wall_p, wall_w : ndarray of int64, shape (W,)
        Particle and wall of each wall contact.
    wall_f : ndarray, shape (W,)
        Wall contact forces, N (>= 0).
    lengths : ndarray, shape (dim,)
        Box side lengths (wall distances) or periodic cell lengths, m.
    periodic : bool
        Periodic cell (no walls) or box between walls.
    """

    positions: np.ndarray
    radii: np.ndarray
    i: np.ndarray
    j: np.ndarray
    branch: np.ndarray
    fn: np.ndarray
    shear: np.ndarray
    wall_p: np.ndarray
    wall_w: np.ndarray
    wall_f: np.ndarray
    lengths: np.ndarray
    periodic: bool = False

    @property
    def dim(self) -> int:
        """Spatial dimension."""
        return int(self.positions.shape[1])

    @property
    def n(self) -> int:
        """Number of particles."""
        return int(self.positions.shape[0])

    @property
    def m(self) -> int:
        """Number of particle-particle contacts."""
        return int(self.i.shape[0])

    @property
    def volume(self) -> float:
        """Area (2D, per unit thickness) or volume (3D) of the box or cell."""
        return float(np.prod(self.lengths))

    @property
    def distance(self) -> np.ndarray:
        """Centre distances ``|l|``, m, shape (M,)."""
        return np.linalg.norm(self.branch, axis=1)

    @property
    def normals(self) -> np.ndarray:
        """Unit normals ``l / |l|``, shape (M, dim)."""
        return self.branch / self.distance[:, None]

    @property
    def arms(self) -> tuple[np.ndarray, np.ndarray]:
        """Lever arms ``(a_i, a_j)`` to the mid-overlap contact point, m, shapes (M,)."""
        d = self.distance
        ov = self.radii[self.i] + self.radii[self.j] - d
        return self.radii[self.i] - 0.5 * ov, self.radii[self.j] - 0.5 * ov

    def subset(self, contacts: np.ndarray, walls: np.ndarray) -> "ContactNetwork":
        """The same particles with only the contacts / wall contacts selected by the masks."""
        return ContactNetwork(self.positions, self.radii, self.i[contacts], self.j[contacts],
                              self.branch[contacts], self.fn[contacts], self.shear[contacts],
                              self.wall_p[walls], self.wall_w[walls], self.wall_f[walls],
                              self.lengths, self.periodic)

    def scaled(self, factor: float) -> "ContactNetwork":
        """The same network with every prestress force multiplied by ``factor``."""
        return ContactNetwork(self.positions, self.radii, self.i, self.j, self.branch,
                              self.fn * factor, self.shear * factor, self.wall_p, self.wall_w,
                              self.wall_f * factor, self.lengths, self.periodic)


def network_from_packing(packing: Packing) -> ContactNetwork:
    """The force-carrying contacts of ``packing`` between its walls.

    Forces are the packing's own: ``packing.material.kn * overlap`` for particle pairs and
    ``packing.material.kw * overlap`` for walls (see the module docstring).
    """
    c = contacts_from_geometry(packing)
    keep = c.normal_force > 0
    wov = wall_overlaps(packing)
    p, w = np.nonzero(wov > 0)
    return ContactNetwork(
        positions=packing.positions, radii=packing.radii,
        i=c.i[keep], j=c.j[keep], branch=c.branch[keep], fn=c.normal_force[keep],
        shear=c.shear_force[keep],
        wall_p=p.astype(np.int64), wall_w=w.astype(np.int64),
        wall_f=packing.material.kw * wov[p, w],
        lengths=packing.lengths.copy(), periodic=False)


def periodic_network(positions: np.ndarray, radii: np.ndarray, cell, kn: float = 0.0,
                     touch: float = 1e-9) -> ContactNetwork:
    """Contact network of particles in a periodic orthorhombic cell.

    Parameters
    ----------
    positions : ndarray, shape (N, dim)
        Centres, m (wrapped into the cell).
    radii : ndarray, shape (N,)
        Radii, m.
    cell : sequence of float, length dim
        Cell side lengths, m.
    kn : float
        Normal stiffness giving the prestress ``fn = kn * max(overlap, 0)``, N/m.
    touch : float
        Pairs closer than ``(r_i + r_j) * (1 + touch)`` are in contact, so a just-touching
        lattice (zero overlap, zero prestress) has its contacts.
    """
    x = np.asarray(positions, float)
    r = np.asarray(radii, float).reshape(-1)
    if x.ndim != 2 or x.shape[1] not in (2, 3) or r.shape != (x.shape[0],):
        raise SetupError(f"positions must be (N, 2|3) and radii (N,), got {x.shape} and {r.shape}")
    L = np.asarray(cell, float).reshape(-1)
    if L.shape != (x.shape[1],) or np.any(~(L > 0)):
        raise SetupError(f"cell = {L.tolist()} must hold {x.shape[1]} positive lengths")
    check_positive("kn", kn, allow_zero=True)
    check_positive("touch", touch, allow_zero=True)
    if 2 * (1 + touch) * r.max() >= 0.5 * L.min():
        raise SetupError("the periodic cell must be more than 4 radii wide (minimum image)")
    xw = np.mod(x, L)
    tree = cKDTree(xw, boxsize=L)
    cutoff = 2.0 * (1 + touch) * float(r.max())
    check_pair_memory(tree, cutoff, "the periodic contact search")
    pairs = tree.query_pairs(cutoff, output_type="ndarray").astype(np.int64)
    pairs.sort(axis=1)
    d = xw[pairs[:, 1]] - xw[pairs[:, 0]]
    d -= L * np.round(d / L)
    dist = np.linalg.norm(d, axis=1)
    rs = r[pairs[:, 0]] + r[pairs[:, 1]]
    keep = dist < rs * (1 + touch)
    pairs, d, dist, rs = pairs[keep], d[keep], dist[keep], rs[keep]
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    pairs, d, dist, rs = pairs[order], d[order], dist[order], rs[order]
    return ContactNetwork(
        positions=xw, radii=r, i=pairs[:, 0].copy(), j=pairs[:, 1].copy(), branch=d,
        fn=kn * np.maximum(rs - dist, 0.0), shear=np.zeros_like(d),
        wall_p=np.zeros(0, np.int64), wall_w=np.zeros(0, np.int64), wall_f=np.zeros(0),
        lengths=L, periodic=True)
