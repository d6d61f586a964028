"""Strain rows of every contact and the sparse stiffness matrix (energy Hessian).

The increment of the elastic energy of a contact ``c = (i, j)`` with normal ``n``, tangents
``t_k`` (1 in 2D, 2 in 3D), lever arms ``a_i, a_j``, length ``L`` and normal prestress ``fn`` is

    dU_c = 1/2 Kn s_n^2 + 1/2 Ks sum_k s_k^2 - 1/2 (fn / L) sum_k g_k^2,

    s_n = n . D,   s_k = t_k . D - (a_i w_i + a_j w_j) . (n x t_k),   g_k = t_k . D,

with ``D = u_j - u_i`` and ``w`` the particle rotations (2D: ``n x t = 1``, the rotation is a
scalar). ``s_n`` is the change of separation (the normal force drops by ``Kn s_n``), ``s_k`` the
tangential displacement of the contact point (the shear force changes by ``-Ks s_k``), and the
last term is the geometric stiffness of the prestress: the Hessian of ``1/2 Kn (R - |l|)^2`` is
``Kn n n^T - (fn / L) (I - n n^T)``, the normal force turning with the branch. A frictionless wall
contact of particle ``p`` with wall ``w`` normal to axis ``a`` adds ``1/2 Kw (u_pa - u_w)^2``;
a flat wall has no geometric term. ``K`` is the sum of ``B^T diag(weights) B`` over those rows.

Degrees of freedom (global numbering): particle translations ``p * dim + a``, rotations (in the
per-particle basis of :mod:`.stability`) ``N * dim + p * nrot + k``, walls ``N * (dim + nrot) + w``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .network import ContactNetwork


def nrot_of(dim: int) -> int:
    """Rotational degrees of freedom per particle: 1 (2D) or 3 (3D)."""
    return 1 if dim == 2 else 3


def tangent_basis(n: np.ndarray) -> np.ndarray:
    """Orthonormal tangents of unit normals ``n``, shape (M, dim-1, dim); 3D: ``t2 = n x t1``."""
    if n.shape[1] == 2:
        return np.stack([-n[:, 1], n[:, 0]], axis=1)[:, None, :]
    k = np.argmin(np.abs(n), axis=1)
    e = np.zeros_like(n)
    e[np.arange(len(n)), k] = 1.0
    t1 = np.cross(n, e)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    return np.stack([t1, t2], axis=1)


@dataclass(frozen=True)
class Rows:
    """Strain rows of a set of contacts: ``s = coef @ q[dofs]``, energy ``1/2 sum weight s^2``.

    Attributes
    ----------
    dofs : ndarray of int64, shape (E, nl)
        Global degrees of freedom each contact acts on.
    coef : ndarray, shape (E, R, nl)
        Row coefficients.
    weight : ndarray, shape (E, R)
        Row stiffnesses, N/m (negative for the geometric rows).
    trans : ndarray, shape (E, R, dim)
        Coefficient vector of each row on ``D = u_j - u_i`` (for the affine strain terms).
    """

    dofs: np.ndarray
    coef: np.ndarray
    weight: np.ndarray
    trans: np.ndarray


def contact_rows(net: ContactNetwork, kn: float, ks: float, rot_basis: np.ndarray,
                 geometric: bool = True) -> Rows:
    """Rows of every particle-particle contact of ``net``.

    Parameters
    ----------
    rot_basis : ndarray, shape (N, nrot, nrot)
        Per-particle rotation basis ``V`` (``w = V w'``; columns of a floating rotation are 0).
    geometric : bool
        Include the geometric (prestress) rows.
    """
    dim, N = net.dim, net.n
    nr = nrot_of(dim)
    n = net.normals
    t = tangent_basis(n)  # (M, dim-1, dim)
    ai, aj = net.arms
    M, nt = len(n), dim - 1
    nl = 2 * (dim + nr)
    R = 1 + nt + (nt if geometric else 0)
    coef = np.zeros((M, R, nl))
    trans = np.zeros((M, R, dim))
    weight = np.zeros((M, R))
    coef[:, 0, :dim] = -n
    coef[:, 0, dim + nr:2 * dim + nr] = n
    trans[:, 0] = n
    weight[:, 0] = kn
    if dim == 2:
        nxt = np.ones((M, 1, 1))
    else:
        nxt = np.stack([t[:, 1], -t[:, 0]], axis=1)  # n x t1 = t2, n x t2 = -t1
    Vi, Vj = rot_basis[net.i], rot_basis[net.j]
    for k in range(nt):
        r = 1 + k
        coef[:, r, :dim] = -t[:, k]
        coef[:, r, dim + nr:2 * dim + nr] = t[:, k]
        coef[:, r, dim:dim + nr] = -ai[:, None] * np.einsum("ma,mab->mb", nxt[:, k], Vi)
        coef[:, r, 2 * dim + nr:] = -aj[:, None] * np.einsum("ma,mab->mb", nxt[:, k], Vj)
        trans[:, r] = t[:, k]
        weight[:, r] = ks
        if geometric:
            g = 1 + nt + k
            coef[:, g, :dim] = -t[:, k]
            coef[:, g, dim + nr:2 * dim + nr] = t[:, k]
            trans[:, g] = t[:, k]
            weight[:, g] = -net.fn / net.distance
    ar = np.arange(dim)
    rr = np.arange(nr)
    dofs = np.concatenate([net.i[:, None] * dim + ar, N * dim + net.i[:, None] * nr + rr,
                           net.j[:, None] * dim + ar, N * dim + net.j[:, None] * nr + rr], axis=1)
    return Rows(dofs.astype(np.int64), coef, weight, trans)


def wall_rows(net: ContactNetwork, kw: float) -> Rows:
    """Rows ``u_pa - u_w`` of every wall contact, weight ``kw``."""
    dim, N = net.dim, net.n
    ndp = dim + nrot_of(dim)
    a = net.wall_w // 2
    W = len(a)
    dofs = np.stack([net.wall_p * dim + a, N * ndp + net.wall_w], axis=1).astype(np.int64)
    coef = np.zeros((W, 1, 2))
    coef[:, 0, 0] = 1.0
    coef[:, 0, 1] = -1.0
    trans = np.zeros((W, 1, dim))
    return Rows(dofs, coef, np.full((W, 1), float(kw)), trans)


def n_dofs(net: ContactNetwork) -> int:
    """Size of the global DOF vector (particles, rotations, and 2*dim walls)."""
    return net.n * (net.dim + nrot_of(net.dim)) + (0 if net.periodic else 2 * net.dim)


def local_matrices(r: Rows) -> np.ndarray:
    """Per-contact matrices ``B^T diag(weight) B``, shape (E, nl, nl)."""
    return np.einsum("era,er,erb->eab", r.coef, r.weight, r.coef)  # 3x faster than matmul here


def scatter_rows(index: np.ndarray, values: np.ndarray, n: int) -> np.ndarray:
    """``out[k] = sum of values[e] over index[e] == k`` (a fast ``np.add.at``), shape (n, ...)."""
    flat = values.reshape(len(index), -1)
    S = sp.csr_matrix((np.ones(len(index)), (index, np.arange(len(index)))), shape=(n, len(index)))
    return np.asarray(S @ flat).reshape((n,) + values.shape[1:])


def assemble(rows: list[Rows], size: int) -> sp.csr_matrix:
    """``K = sum B^T diag(weight) B`` over every row set, as CSR of shape (size, size)."""
    data, ii, jj = [], [], []
    for r in rows:
        if len(r.dofs) == 0:
            continue
        kl = local_matrices(r)
        nl = r.dofs.shape[1]
        ii.append(np.repeat(r.dofs, nl, axis=1).reshape(-1))
        jj.append(np.tile(r.dofs, (1, nl)).reshape(-1))
        data.append(kl.reshape(-1))
    if not data:
        return sp.csr_matrix((size, size))
    K = sp.coo_matrix((np.concatenate(data), (np.concatenate(ii), np.concatenate(jj))),
                      shape=(size, size)).tocsr()
    K.sum_duplicates()
    return K


def row_values(r: Rows, q: np.ndarray) -> np.ndarray:
    """Row strains ``s = coef @ q[dofs]``, shape (E, R) (``q`` may be (size,) or (size, k))."""
    if q.ndim == 1:
        return np.einsum("era,ea->er", r.coef, q[r.dofs])
    return np.einsum("era,eak->erk", r.coef, q[r.dofs])
