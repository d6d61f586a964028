"""Compiled (numba) per-contact stiffness blocks for large networks.

The same energy Hessian as :func:`simulators.linear.assembly.contact_rows` followed by
:func:`~simulators.linear.assembly.local_matrices`, computed contact by contact without the
(C, R, 12) rows and (C, 12, 12) local matrices: for each contact the blocks
``(ii, ij, jj)`` of ``sum_r w_r c_r c_r^T`` over its strain rows ``c_r`` (normal, tangential,
and geometric), in the per-particle layout ``[u (dim), w' (nrot)]``. ``tests/simulators/linear/
test_blocks.py`` checks it against the numpy path to rounding.

Compiled on first use and cached (``cache=True``); :mod:`.blocks` uses it only from
:data:`~simulators.linear.blocks.NUMBA_MIN_CONTACTS` contacts on, so small runs never compile it.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, error_model="numpy")
def _contact_row(c, r, n, t, nxt, ai, aj, Vi, Vj, kn, ks, g, ci, cj):  # pragma: no cover - compiled
    """Fill ``ci``, ``cj`` (shape (ndp,)) with strain row ``r`` of contact ``c``; return its
    weight (0: the row is absent). Rows: 0 normal, 1..nt tangential, nt+1..2nt geometric."""
    dim = n.shape[1]
    nt = t.shape[1]
    nr = Vi.shape[1]
    for a in range(dim + nr):
        ci[a] = 0.0
        cj[a] = 0.0
    if r == 0:
        for a in range(dim):
            ci[a] = -n[c, a]
            cj[a] = n[c, a]
        return kn
    if r <= nt:
        k = r - 1
        for a in range(dim):
            ci[a] = -t[c, k, a]
            cj[a] = t[c, k, a]
        for b in range(nr):
            si = 0.0
            sj = 0.0
            for a in range(nr):
                si += nxt[c, k, a] * Vi[c, a, b]
                sj += nxt[c, k, a] * Vj[c, a, b]
            ci[dim + b] = -ai[c] * si
            cj[dim + b] = -aj[c] * sj
        return ks
    k = r - 1 - nt
    if g[c] == 0.0:
        return 0.0
    for a in range(dim):
        ci[a] = -t[c, k, a]
        cj[a] = t[c, k, a]
    return -g[c]


@njit(cache=True, parallel=True, error_model="numpy")
def contact_blocks_kernel(n, t, nxt, ai, aj, Vi, Vj, kn, ks, g, out):  # pragma: no cover - compiled
    """Fill ``out[c] = (K_ii, K_ij, K_jj)`` of every contact ``c``.

    Parameters
    ----------
    n : (C, dim) unit normals;  t : (C, nt, dim) tangents;  nxt : (C, nt, nrot) ``n x t_k``
    ai, aj : (C,) lever arms, m;  Vi, Vj : (C, nrot, nrot) rotation bases
    kn, ks : float, N/m;  g : (C,) geometric weight ``fn / L`` (0 without it), N/m
    out : (C, 3, ndp, ndp) output
    """
    C, dim = n.shape
    nt = t.shape[1]
    nr = Vi.shape[1]
    ndp = dim + nr
    for c in prange(C):
        ci = np.zeros(ndp)
        cj = np.zeros(ndp)
        for r in range(1 + 2 * nt):
            w = _contact_row(c, r, n, t, nxt, ai, aj, Vi, Vj, kn, ks, g, ci, cj)
            if w == 0.0:
                continue
            for a in range(ndp):
                wa_i = w * ci[a]
                wa_j = w * cj[a]
                for b in range(ndp):
                    out[c, 0, a, b] += wa_i * ci[b]
                    out[c, 1, a, b] += wa_i * cj[b]
                    out[c, 2, a, b] += wa_j * cj[b]


@njit(cache=True, error_model="numpy")
def diagonal_blocks_kernel(i, j, n, t, nxt, ai, aj, Vi, Vj, kn, ks, g, out):  # pragma: no cover - compiled
    """Add the blocks ``K_ii`` of every contact ``c = (i[c], j[c])`` to ``out[i[c]]`` and
    ``K_jj`` to ``out[j[c]]`` (serial: no two contacts race for a particle).

    Parameters
    ----------
    i, j : (C,) particles of each contact; the other inputs as :func:`contact_blocks_kernel`
    out : (N, ndp, ndp) per-particle blocks, added to
    """
    C, dim = n.shape
    nt = t.shape[1]
    nr = Vi.shape[1]
    ndp = dim + nr
    ci = np.zeros(ndp)
    cj = np.zeros(ndp)
    for c in range(C):
        p, q = i[c], j[c]
        for r in range(1 + 2 * nt):
            w = _contact_row(c, r, n, t, nxt, ai, aj, Vi, Vj, kn, ks, g, ci, cj)
            if w == 0.0:
                continue
            for a in range(ndp):
                wa_i = w * ci[a]
                wa_j = w * cj[a]
                for b in range(ndp):
                    out[p, a, b] += wa_i * ci[b]
                    out[q, a, b] += wa_j * cj[b]


@njit(cache=True)
def add_diagonal_kernel(i, j, blocks, out):  # pragma: no cover - compiled
    """``out[i[c]] += blocks[c, 0]``, ``out[j[c]] += blocks[c, 2]`` for every contact ``c``
    (serial). ``blocks`` (C, 3, ndp, ndp), ``out`` (N, ndp, ndp)."""
    C = blocks.shape[0]
    ndp = blocks.shape[2]
    for c in range(C):
        p, q = i[c], j[c]
        for a in range(ndp):
            for b in range(ndp):
                out[p, a, b] += blocks[c, 0, a, b]
                out[q, a, b] += blocks[c, 2, a, b]


@njit(cache=True, inline="always")
def _bsr_row(indptr, indices, data, x, out, bi, R):  # pragma: no cover - compiled
    """``out[row bi] = (A x)[row bi]``, ``R`` the block size (a constant where inlined)."""
    row = bi * R
    for a in range(R):
        s = 0.0
        for k in range(indptr[bi], indptr[bi + 1]):
            col = indices[k] * R
            for b in range(R):
                s += data[k, a, b] * x[col + b]
        out[row + a] = s


@njit(cache=True, parallel=True)
def bsr_product_3(indptr, indices, data, x, out):  # pragma: no cover - compiled
    """:func:`bsr_product_kernel` for 3 x 3 blocks (2D)."""
    for bi in prange(indptr.shape[0] - 1):
        _bsr_row(indptr, indices, data, x, out, bi, 3)


@njit(cache=True, parallel=True)
def bsr_product_6(indptr, indices, data, x, out):  # pragma: no cover - compiled
    """:func:`bsr_product_kernel` for 6 x 6 blocks (3D)."""
    for bi in prange(indptr.shape[0] - 1):
        _bsr_row(indptr, indices, data, x, out, bi, 6)


def bsr_product_kernel(indptr, indices, data, x, out):
    """``out = A x`` for the BSR matrix ``(data, indices, indptr)``, block rows in parallel.

    Each output entry is one thread's sum over its block row in storage order, so the result
    does not depend on the thread count. ``data`` may be float32 (read as such, summed in
    float64): half the memory traffic of the float64 product, which is what bounds it. The block
    size is a compile-time constant of the kernel (3 in 2D, 6 in 3D), so its loops unroll.

    Parameters
    ----------
    indptr : (nb + 1,) int;  indices : (nnzb,) int;  data : (nnzb, R, R) float32 or float64,
    R = 3 or 6;  x : (nb * R,) float64;  out : (nb * R,) float64, overwritten
    """
    R = data.shape[1]
    if R == 3:
        bsr_product_3(indptr, indices, data, x, out)
    elif R == 6:
        bsr_product_6(indptr, indices, data, x, out)
    else:
        raise ValueError(f"block size {R} is not 3 (2D) or 6 (3D)")
