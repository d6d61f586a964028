"""Rattlers and floating rotations: what is taken out before the solve, and why it is exact.

Two kinds of zero modes make the stiffness matrix singular:

* **Floating rotations.** The rotation ``w`` of a particle enters only through ``w . (n x t_k)``
  of its contacts, i.e. through ``(I - n n^T) w`` (3D). A rotation about a line through every
  contact normal (one contact, or collinear contacts), or any rotation of a particle touching only
  frictionless walls (or with ``Ks = 0``), stores no energy and couples to nothing. The
  per-particle rotation block ``sum_c (I - n_c n_c^T)`` is diagonalised; its null directions are
  fixed at zero. That changes no other displacement (their rows and columns are exactly zero).
* **Rattlers.** A particle that its contacts cannot hold even with every neighbour fixed (no
  contact, a single contact, a particle rolling on a frictionless wall...) has a singular or
  indefinite local block ``K_pp`` (its translations and remaining rotations). Such particles are
  removed with their contacts, repeatedly, since removing one may release a neighbour. Finally
  only clusters of the contact graph that are held in every direction remain: in a box, those that
  touch walls normal to every axis (the walls are frictionless, so nothing else stops a sliding
  cluster); in a periodic cell, the largest cluster.

The forces of removed contacts are unbalanced by the removal, but a rattler in equilibrium
carries (next to) no force, so the removal changes the response by that (tiny) amount.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..errors import RunError
from .assembly import nrot_of
from .blocks import diagonal_blocks
from .network import ContactNetwork

#: Relative eigenvalue below which a rotation floats or a particle is not held.
TOL = 1e-9


@dataclass(frozen=True)
class Held:
    """What survives the stability filter.

    Attributes
    ----------
    particles : ndarray of bool, shape (N,)
        Particles kept.
    contacts : ndarray of bool, shape (M,)
        Particle-particle contacts kept (both particles kept).
    walls : ndarray of bool, shape (W,)
        Wall contacts kept.
    rot_basis : ndarray, shape (N, nrot, nrot)
        Rotation basis per particle (columns); floating directions are zero columns.
    floating : ndarray of bool, shape (N, nrot)
        Rotation DOFs fixed at zero (floating, or of a removed particle).
    n_removed : int
        Particles removed (rattlers and unheld clusters).
    n_floating : int
        Floating rotation directions of kept particles.
    """

    particles: np.ndarray
    contacts: np.ndarray
    walls: np.ndarray
    rot_basis: np.ndarray
    floating: np.ndarray
    n_removed: int
    n_floating: int


def rotation_basis(net: ContactNetwork, contacts: np.ndarray, ks: float,
                   rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per-particle rotation eigenbasis and its floating directions.

    Parameters
    ----------
    contacts : ndarray of bool, shape (M,)
        The contacts that count.
    rows : ndarray of int, optional
        Only these particles' bases are computed (the others: zero, floating); default all.

    Returns
    -------
    basis : ndarray, shape (N, nrot, nrot)
    floating : ndarray of bool, shape (N, nrot)
    """
    dim, N = net.dim, net.n
    i, j = net.i[contacts], net.j[contacts]
    if dim == 2:
        cnt = np.bincount(i, minlength=N) + np.bincount(j, minlength=N)
        floating = ((cnt == 0) | (ks <= 0))[:, None]
        if rows is not None:
            floating = floating.copy()
            floating[np.setdiff1d(np.arange(N), rows)] = True
        basis = np.where(floating[:, :, None], 0.0, 1.0)
        return basis, floating
    n = net.normals[contacts]
    block = np.zeros((N, 3, 3))
    for a in range(3):  # sum over contacts of I - n n^T, one entry at a time (no (M, 3, 3) array)
        for b in range(a, 3):
            w = (1.0 if a == b else 0.0) - n[:, a] * n[:, b]
            block[:, a, b] = np.bincount(i, w, minlength=N) + np.bincount(j, w, minlength=N)
            block[:, b, a] = block[:, a, b]
    del n
    if rows is None:
        lam, vec = np.linalg.eigh(block)
    else:
        lam = np.zeros((N, 3))
        vec = np.zeros((N, 3, 3))
        lam[rows], vec[rows] = np.linalg.eigh(block[rows])
    floating = (lam < TOL * np.maximum(lam[:, -1:], 1.0)) | (ks <= 0)
    basis = vec * (~floating)[:, None, :]
    return basis, floating


def _local_blocks(net: ContactNetwork, contacts, walls, kn, ks, kw, basis, floating, geometric, fill,
                  rows=None):
    """Per-particle blocks ``K_pp`` over (translations, rotations / radius) of the particles
    ``rows`` (default all), shape (len(rows), ndp, ndp); ``contacts`` and ``walls`` must hold
    every contact of those particles."""
    dim, N = net.dim, net.n
    nr = nrot_of(dim)
    ndp = dim + nr
    K = diagonal_blocks(net, contacts, kn, ks, basis, geometric)
    np.add.at(K, (net.wall_p[walls], net.wall_w[walls] // 2, net.wall_w[walls] // 2), kw)
    if rows is not None:
        K, floating, radii = K[rows], floating[rows], net.radii[rows]
    else:
        radii = net.radii
    n = len(radii)
    s = np.concatenate([np.ones((n, dim)), 1.0 / radii[:, None] * np.ones((n, nr))], axis=1)
    K *= s[:, :, None] * s[:, None, :]
    fl = np.concatenate([np.zeros((n, dim), bool), floating], axis=1)
    K[fl[:, :, None] & np.eye(ndp, dtype=bool)[None]] = fill  # fixed DOFs: a stiff diagonal
    return K


def held_by_contacts(net: ContactNetwork, kn: float, ks: float, kw: float,
                     geometric: bool = True) -> tuple[np.ndarray, int]:
    """The particles whose contacts hold them with every neighbour fixed, found by rounds of
    removal (the first part of :func:`held_subset`).

    Each round checks the local blocks of the particles next to the last round's removals (the
    first round: every particle), since no other block changed; it removes those not positive
    definite (relative eigenvalue below ``TOL * 1e3``).

    Returns
    -------
    keep : ndarray of bool, shape (N,)
    rounds : int
        Rounds that removed something.
    """
    N = net.n
    keep = np.ones(N, bool)
    kmax = max(kn, ks, kw if not net.periodic else 0.0)
    scale = kmax * TOL * 1e3
    rows = np.arange(N)  # particles whose local block is (re)checked this round
    rounds = 0
    while True:
        contacts = keep[net.i] & keep[net.j]
        if not contacts.any():
            raise RunError(f"no particle is held at Kn = {kn:g} N/m, Ks = {ks:g} N/m: removing the "
                           "particles that cannot carry load left no contact, so the packing is not "
                           "jammed at these stiffnesses and has no elastic response")
        # only the blocks that lost a contact in the last round can have changed: the contacts
        # and walls of those particles are enough (the first round checks every particle)
        active = np.zeros(N, bool)
        active[rows] = True
        near = contacts & (active[net.i] | active[net.j])
        walls = keep[net.wall_p] & active[net.wall_p]
        basis, floating = rotation_basis(net, near, ks, None if len(rows) == N else rows)
        K = _local_blocks(net, near, walls, kn, ks, kw, basis, floating, geometric, kmax,
                          None if len(rows) == N else rows)
        if not np.all(np.isfinite(K)):  # eigvalsh would fail with a LinAlgError
            raise RunError(f"the contact stiffness blocks overflow float64 at Kn = {kn:g} N/m, Ks = {ks:g} N/m "
                           f"(kw = {kw:g} N/m): stiffnesses this large have no finite response")
        bad = rows[np.linalg.eigvalsh(K)[:, 0] < scale]
        if not len(bad):
            return keep, rounds
        rounds += 1
        keep[bad] = False
        lost = np.zeros(N, bool)
        lost[bad] = True
        hit = contacts & (lost[net.i] | lost[net.j])
        nb = np.zeros(N, bool)
        nb[net.i[hit]] = True
        nb[net.j[hit]] = True
        rows = np.flatnonzero(nb & keep)
        if not len(rows):
            return keep, rounds


def held_subset(net: ContactNetwork, kn: float, ks: float, kw: float, geometric: bool = True) -> Held:
    """Remove rattlers and fix floating rotations of ``net`` (see the module docstring).

    Parameters
    ----------
    kn, ks, kw : float
        Stiffnesses of the test, N/m (``kw`` is ignored in a periodic cell).
    geometric : bool
        Whether the geometric stiffness is part of the problem (it can destabilise a particle).
    """
    N = net.n
    dim = net.dim
    keep, _ = held_by_contacts(net, kn, ks, kw, geometric)
    # clusters held in every direction
    contacts = keep[net.i] & keep[net.j]
    g = sp.coo_matrix((np.ones(int(contacts.sum())), (net.i[contacts], net.j[contacts])), shape=(N, N))
    ncomp, label = connected_components(g, directed=False)
    if net.periodic:
        sizes = np.bincount(label[keep], minlength=ncomp)
        good = np.zeros(ncomp, bool)
        if keep.any():
            good[np.argmax(sizes)] = True
    else:
        walls = keep[net.wall_p]
        touched = np.zeros((ncomp, dim), bool)
        touched[label[net.wall_p[walls]], net.wall_w[walls] // 2] = True
        good = touched.all(axis=1)
    keep &= good[label]
    contacts = keep[net.i] & keep[net.j]
    walls = keep[net.wall_p]
    basis, floating = rotation_basis(net, contacts, ks)
    floating = floating | ~keep[:, None]
    basis = basis * keep[:, None, None]
    return Held(particles=keep, contacts=contacts, walls=walls, rot_basis=basis, floating=floating,
                n_removed=int(N - keep.sum()), n_floating=int(floating[keep].sum()))

