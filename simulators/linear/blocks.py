"""The wall tests' stiffness matrix as a block-sparse (BSR) particle matrix, assembled in chunks.

The energy Hessian of :mod:`.assembly` is regrouped by particle: particle ``p`` owns the
``ndp = dim + nrot`` degrees of freedom ``p * ndp + k`` (its translations, then its rotations in
the per-particle basis of :mod:`.stability`), so the particle part of ``K`` is a BSR matrix of
``ndp x ndp`` blocks: one diagonal block per particle and two off-diagonal blocks per contact.
The ``2 dim`` wall positions are kept apart (their coupling ``K_pw`` to the particles touching a
wall, and their diagonal ``K_ww``), so both tests of a packing share one particle matrix and one
preconditioner, and the test's boundary conditions only choose which walls are unknowns.

Degrees of freedom that carry no stiffness (every DOF of a removed particle, every floating
rotation) keep their place with a unit diagonal entry and zero right-hand side: they solve to
exactly zero and the others see the reduced system of :mod:`.walltest` unchanged.

The matrix is stored symmetrically scaled by its diagonal, ``A = S K S`` with
``S = diag(K)^-1/2`` (translations and rotations then have the same unit, and every diagonal
entry is 1); the solve is ``A y = S b``, ``x = S y``.

Memory: contacts are processed ``CHUNK`` at a time, so the only arrays of size O(contacts) kept
are the BSR blocks (``(N + 2 M) ndp^2`` floats: 2.6 GB for 1e6 spheres with 4e6 contacts) and
int32 block indices; the (M, 12, 12) local matrices and (M, R, 12) strain rows of the whole
network are never held at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..errors import RunError
from .assembly import contact_rows, local_matrices, nrot_of, tangent_basis
from .network import ContactNetwork

#: Contacts per chunk of the chunked passes (blocks of a chunk: CHUNK * 0.9 kB in 3D).
CHUNK = 200_000

#: Networks of at least this many contacts use the compiled kernel of :mod:`._kernels`
#: (smaller ones the numpy path, so they never wait for numba to compile it).
NUMBA_MIN_CONTACTS = 50_000


def chunks(index: np.ndarray, size: int = CHUNK):
    """Successive slices of ``index`` (ndarray of int) of at most ``size`` entries."""
    for s in range(0, len(index), size):
        yield index[s:s + size]


def chunk_network(net: ContactNetwork, idx: np.ndarray) -> ContactNetwork:
    """The contacts ``idx`` (ndarray of int, shape (C,)) of ``net``, without its wall contacts."""
    none = np.zeros(0, np.int64)
    return net.subset(idx, none)


def diagonal_blocks(net: ContactNetwork, contacts: np.ndarray, kn: float, ks: float,
                    basis: np.ndarray, geometric: bool = True) -> np.ndarray:
    """Per-particle diagonal blocks ``K_pp`` of the particle-particle contacts ``contacts``.

    Parameters
    ----------
    net : ContactNetwork
    contacts : ndarray of bool, shape (M,)
        Contacts included.
    kn, ks : float
        Contact stiffnesses, N/m.
    basis : ndarray, shape (N, nrot, nrot)
        Per-particle rotation basis (:func:`simulators.linear.stability.rotation_basis`).
    geometric : bool
        Include the geometric stiffness of the prestress.

    Returns
    -------
    ndarray, shape (N, ndp, ndp)
        Blocks over (translations m, rotations rad); N/m, N, N m.
    """
    N, ndp = net.n, net.dim + nrot_of(net.dim)
    compiled = int(np.count_nonzero(contacts)) >= NUMBA_MIN_CONTACTS
    if compiled:
        from ._kernels import diagonal_blocks_kernel

        out3 = np.zeros((N, ndp, ndp))
        for idx in chunks(np.flatnonzero(contacts)):
            sub = chunk_network(net, idx)
            diagonal_blocks_kernel(sub.i, sub.j, *_kernel_inputs(sub, kn, ks, basis, geometric), out3)
        return out3
    out = np.zeros((N, ndp * ndp))
    for idx in chunks(np.flatnonzero(contacts)):
        sub = chunk_network(net, idx)
        _add_diagonal(out, sub, contact_blocks(sub, kn, ks, basis, geometric, False))
    return out.reshape(N, ndp, ndp)


def _kernel_inputs(sub: ContactNetwork, kn: float, ks: float, basis: np.ndarray, geometric: bool):
    """The arrays and scalars the kernels of :mod:`._kernels` take for the contacts of ``sub``:
    ``(n, t, nxt, ai, aj, Vi, Vj, kn, ks, g)``."""
    dim, C = sub.dim, sub.m
    n = np.ascontiguousarray(sub.normals)
    t = np.ascontiguousarray(tangent_basis(n))
    if dim == 2:
        nxt = np.ones((C, 1, 1))
    else:
        nxt = np.ascontiguousarray(np.stack([t[:, 1], -t[:, 0]], axis=1))
    ai, aj = sub.arms
    g = sub.fn / sub.distance if geometric else np.zeros(C)
    return (n, t, nxt, np.ascontiguousarray(ai), np.ascontiguousarray(aj),
            np.ascontiguousarray(basis[sub.i]), np.ascontiguousarray(basis[sub.j]),
            float(kn), float(ks), np.ascontiguousarray(g, dtype=float))


def contact_blocks(sub: ContactNetwork, kn: float, ks: float, basis: np.ndarray,
                   geometric: bool = True, compiled: bool = False) -> np.ndarray:
    """Blocks ``(K_ii, K_ij, K_jj)`` of every contact of ``sub``, shape (C, 3, ndp, ndp).

    ``K_ji = K_ij^T``. ``compiled`` uses the numba kernel (:mod:`._kernels`), else the numpy
    rows of :func:`~simulators.linear.assembly.contact_rows`; the two agree to rounding.
    """
    dim = sub.dim
    nr = nrot_of(dim)
    ndp = dim + nr
    C = sub.m
    if not compiled or C == 0:
        kl = local_matrices(contact_rows(sub, kn, ks, basis, geometric))
        return np.stack([kl[:, :ndp, :ndp], kl[:, :ndp, ndp:], kl[:, ndp:, ndp:]], axis=1)
    from ._kernels import contact_blocks_kernel

    out = np.zeros((C, 3, ndp, ndp))
    contact_blocks_kernel(*_kernel_inputs(sub, kn, ks, basis, geometric), out)
    return out


def _add_diagonal(out: np.ndarray, sub: ContactNetwork, blocks: np.ndarray, compiled: bool = False) -> None:
    """``out[p] += `` the (i, i) and (j, j) blocks ``blocks[:, 0]``, ``blocks[:, 2]``, in place.

    ``out`` has shape (N, ndp * ndp) or (N, ndp, ndp); ``compiled``: the serial numba scatter.
    """
    C = len(blocks)
    if C == 0:
        return
    N = len(out)
    if compiled:
        from ._kernels import add_diagonal_kernel

        add_diagonal_kernel(sub.i, sub.j, blocks, out.reshape(N, blocks.shape[2], blocks.shape[3]))
        return
    flat = out.reshape(N, -1)
    bi, bj = blocks[:, 0].reshape(C, -1), blocks[:, 2].reshape(C, -1)
    for e in range(flat.shape[1]):  # one entry of the blocks at a time
        flat[:, e] += np.bincount(sub.i, bi[:, e], minlength=N) + np.bincount(sub.j, bj[:, e], minlength=N)


@dataclass
class BlockSystem:
    """The particle stiffness matrix of a held network, and its coupling to the walls.

    Attributes
    ----------
    Kpp : scipy.sparse.bsr_matrix, shape (N * ndp, N * ndp)
        Scaled particle block ``S_p K_pp S_p`` (unit diagonal), ``ndp x ndp`` blocks, int32
        indices; fixed DOFs are identity rows.
    Kpw : scipy.sparse.csr_matrix, shape (N * ndp, 2 * dim)
        Unscaled particle-wall coupling (``-Kw`` per wall contact), N/m.
    Kww : ndarray, shape (2 * dim,)
        Unscaled wall diagonal (``Kw`` times the wall's contacts), N/m.
    scale : ndarray, shape (N * ndp,)
        ``S_p = diag(K_pp)^-1/2`` (fixed DOFs: ``Kn^-1/2``), m / sqrt(N) or rad / sqrt(N m).
    fixed : ndarray of bool, shape (N * ndp,)
        DOFs fixed at zero (removed particles, floating rotations).
    dim : int
    cache : dict
        Solver state shared by the tests of this matrix (the AMG hierarchy of :mod:`.solve`).
    """

    Kpp: sp.bsr_matrix
    Kpw: sp.csr_matrix
    Kww: np.ndarray
    fixed: np.ndarray
    scale: np.ndarray
    dim: int
    cache: dict = field(default_factory=dict)

    @property
    def ndp(self) -> int:
        """Degrees of freedom per particle."""
        return self.dim + nrot_of(self.dim)


def assemble_blocks(net: ContactNetwork, contacts: np.ndarray, walls: np.ndarray,
                    keep: np.ndarray, floating: np.ndarray, basis: np.ndarray,
                    kn: float, ks: float, kw: float, geometric: bool = True) -> BlockSystem:
    """Assemble the :class:`BlockSystem` of the held part of ``net``.

    Parameters
    ----------
    net : ContactNetwork
        Box network (N particles, M contacts, W wall contacts).
    contacts : ndarray of bool, shape (M,)
        Contacts kept (both particles held).
    walls : ndarray of bool, shape (W,)
        Wall contacts kept.
    keep : ndarray of bool, shape (N,)
        Particles kept.
    floating : ndarray of bool, shape (N, nrot)
        Rotation DOFs fixed at zero.
    basis : ndarray, shape (N, nrot, nrot)
        Rotation basis.
    kn, ks, kw : float
        Stiffnesses, N/m.
    geometric : bool
        Include the geometric stiffness.
    """
    dim, N = net.dim, net.n
    ndp = dim + nrot_of(dim)
    c = np.flatnonzero(contacts)
    M = len(c)
    ci, cj = net.i[c], net.j[c]
    rows = np.concatenate([np.arange(N, dtype=np.int64), ci, cj])
    cols = np.concatenate([np.arange(N, dtype=np.int64), cj, ci])
    key = rows * N + cols
    order = np.argsort(key, kind="stable")
    ks_ = key[order]
    dup = bool(M) and bool(np.any(ks_[1:] == ks_[:-1]))
    if dup:  # repeated pairs (not made by the packing readers): sum their blocks
        uniq, inv = np.unique(key, return_inverse=True)
        slot = inv.astype(np.int64)
        brow, bcol = uniq // N, uniq % N
    else:
        slot = np.empty(len(key), np.int64)
        slot[order] = np.arange(len(key))
        brow, bcol = rows[order], cols[order]
    del key, ks_, order, rows, cols
    nb = int(slot.max()) + 1
    itype = np.int32 if nb < 2**31 - 1 else np.int64
    indptr = np.concatenate([[0], np.cumsum(np.bincount(brow, minlength=N))]).astype(itype)
    indices = bcol.astype(itype)
    del brow, bcol
    data = np.zeros((nb, ndp, ndp))
    diag = np.zeros((N, ndp * ndp))
    compiled = M >= NUMBA_MIN_CONTACTS
    for s in range(0, M, CHUNK):
        idx = c[s:s + CHUNK]
        sub = chunk_network(net, idx)
        kb = contact_blocks(sub, kn, ks, basis, geometric, compiled)
        _add_diagonal(diag, sub, kb, compiled)
        up, lo = slot[N + s:N + s + len(idx)], slot[N + M + s:N + M + s + len(idx)]
        if dup:
            np.add.at(data, up, kb[:, 1])
            np.add.at(data, lo, kb[:, 1].transpose(0, 2, 1))
        else:
            data[up] = kb[:, 1]
            data[lo] = kb[:, 1].transpose(0, 2, 1)
        del kb
    diag = diag.reshape(N, ndp, ndp)
    # wall springs u_pa - u_w
    wp, ww = net.wall_p[walls], net.wall_w[walls]
    a = ww // 2
    np.add.at(diag, (wp, a, a), kw)
    fixed = np.concatenate([np.broadcast_to(~keep[:, None], (N, dim)), floating], axis=1)
    diag[fixed[:, :, None] & np.eye(ndp, dtype=bool)[None]] = kn
    if dup:
        np.add.at(data, slot[:N], diag)
    else:
        data[slot[:N]] = diag
    dd = np.einsum("pkk->pk", diag)
    if not np.all(dd > 0):
        raise RunError(f"{int(np.count_nonzero(dd <= 0))} diagonal entries of the stiffness matrix are "
                       "not positive; the held network is not stable (is the packing jammed?)")
    sc = 1.0 / np.sqrt(dd)  # (N, ndp)
    del dd
    del diag, slot
    brow = np.repeat(np.arange(N, dtype=itype), np.diff(indptr))
    for s0 in range(0, nb, 4 * CHUNK):  # data <- S data S, a slab of blocks at a time
        sl = slice(s0, s0 + 4 * CHUNK)
        data[sl] *= sc[brow[sl], :, None] * sc[indices[sl], None, :]
    del brow
    Kpp = sp.bsr_matrix((data, indices, indptr), shape=(N * ndp, N * ndp))
    Kpw = sp.csr_matrix((np.full(len(wp), -float(kw)), (wp * ndp + a, ww)), shape=(N * ndp, 2 * dim))
    Kww = np.bincount(ww, minlength=2 * dim).astype(float) * kw
    return BlockSystem(Kpp, Kpw, Kww, fixed.reshape(-1), sc.reshape(-1), dim)


def rigid_modes(net: ContactNetwork, basis: np.ndarray) -> np.ndarray:
    """Rigid-body modes of the particle DOFs (the AMG near-null space), unscaled.

    Translations ``u_p = e_a``, and rotations ``u_p = e_k x (x_p - x_c)`` with the particle
    rotations ``w_p = e_k`` in their own basis (``V_p^T e_k``; 2D: ``V_p``).

    Parameters
    ----------
    basis : ndarray, shape (N, nrot, nrot)

    Returns
    -------
    ndarray, shape (N * ndp, dim * (dim + 1) / 2)
        Columns in m (translations) and m / rad, rad (rotations).
    """
    dim, N = net.dim, net.n
    nr = nrot_of(dim)
    x = net.positions - net.positions.mean(axis=0)
    nb = 3 if dim == 2 else 6
    B = np.zeros((N, dim + nr, nb))
    for a in range(dim):
        B[:, a, a] = 1.0
    if dim == 2:
        B[:, 0, 2] = -x[:, 1]
        B[:, 1, 2] = x[:, 0]
        B[:, 2, 2] = basis[:, 0, 0]
    else:
        for k in range(3):
            e = np.zeros(3)
            e[k] = 1.0
            B[:, :3, 3 + k] = np.cross(e, x)
            B[:, 3:, 3 + k] = basis[:, k, :]  # (V^T e_k)_b = V[k, b]
    return B.reshape(N * (dim + nr), nb)


def contact_strain_rates(net: ContactNetwork, contacts: np.ndarray, basis: np.ndarray,
                         X: np.ndarray, kn: float, ks: float) -> tuple[np.ndarray, np.ndarray]:
    """Normal and tangential force rates of the contacts ``contacts`` for the displacement ``X``.

    Parameters
    ----------
    X : ndarray, shape (N, ndp)
        Particle translations (m) and rotations (rad, in ``basis``) per unit axial strain.

    Returns
    -------
    dfn : ndarray, shape (M,)
        ``-Kn s_n``, N (zero for contacts not in ``contacts``).
    dft : ndarray, shape (M, dim)
        ``-Ks sum_k s_k t_k``, N.
    """
    dim = net.dim
    nt = dim - 1
    dfn = np.zeros(net.m)
    dft = np.zeros((net.m, dim))
    for idx in chunks(np.flatnonzero(contacts)):
        sub = chunk_network(net, idx)
        n = sub.normals
        t = tangent_basis(n)
        ai, aj = sub.arms
        Xi, Xj = X[sub.i], X[sub.j]
        D = Xj[:, :dim] - Xi[:, :dim]
        wi = np.einsum("cab,cb->ca", basis[sub.i], Xi[:, dim:])  # global rotations
        wj = np.einsum("cab,cb->ca", basis[sub.j], Xj[:, dim:])
        arm = ai[:, None] * wi + aj[:, None] * wj
        if dim == 2:
            s_t = np.einsum("cd,cd->c", t[:, 0], D) - arm[:, 0]  # n x t = 1
            dft[idx] = -ks * s_t[:, None] * t[:, 0]
        else:
            nxt = np.stack([t[:, 1], -t[:, 0]], axis=1)
            s_t = np.einsum("ckd,cd->ck", t, D) - np.einsum("ckd,cd->ck", nxt, arm)
            dft[idx] = -ks * np.einsum("ck,ckd->cd", s_t, t)
        dfn[idx] = -kn * np.einsum("cd,cd->c", n, D)
    return dfn, dft
