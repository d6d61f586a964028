"""Verlet neighbour list with a skin: pairs ``i < j`` with ``|x_j - x_i| < r_i + r_j + skin``.

The list is rebuilt only when some particle (or wall) has moved more than half the skin since
the last build, so no contact can be missed in between. Two builders give the same sorted list:
a numba cell list (``"cells"``) and scipy's ``cKDTree.query_pairs`` (``"kdtree"``). Contact
history (the tangential springs) is carried across rebuilds by a sorted merge on ``(i, j)``.
The per-particle CSR list used to gather pair forces deterministically is built here too.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange
from scipy.spatial import cKDTree

NEIGHBOUR_METHODS = ("cells", "kdtree")


@njit(cache=True)
def _cell_index(dim, x, lo, inv, ncell):
    n = x.shape[0]
    cid = np.empty(n, np.int64)
    for p in range(n):
        c = 0
        for a in range(dim):
            q = int((x[p, a] - lo[a]) * inv[a])
            if q < 0:
                q = 0
            elif q >= ncell[a]:
                q = ncell[a] - 1
            c = c * ncell[a] + q
        cid[p] = c
    return cid


@njit(cache=True)
def _scan(i, dim, x, r, skin, cid, ncell, start, order, out, base, write):
    """Neighbours ``j > i`` of particle ``i`` in the 3^dim cells around it; count (and write)."""
    c = cid[i]
    lo2 = 0
    hi2 = 0
    if dim == 3:
        q2 = c % ncell[2]
        c //= ncell[2]
        lo2 = max(q2 - 1, 0)
        hi2 = min(q2 + 1, ncell[2] - 1)
    q1 = c % ncell[1]
    q0 = c // ncell[1]
    cnt = 0
    for c0 in range(max(q0 - 1, 0), min(q0 + 1, ncell[0] - 1) + 1):
        for c1 in range(max(q1 - 1, 0), min(q1 + 1, ncell[1] - 1) + 1):
            for c2 in range(lo2, hi2 + 1):
                cc = c0 * ncell[1] + c1
                if dim == 3:
                    cc = cc * ncell[2] + c2
                for q in range(start[cc], start[cc + 1]):
                    j = order[q]
                    if j <= i:
                        continue
                    d2 = 0.0
                    for a in range(dim):
                        dd = x[j, a] - x[i, a]
                        d2 += dd * dd
                    cut = r[i] + r[j] + skin
                    if d2 < cut * cut:
                        if write:
                            out[base + cnt] = j
                        cnt += 1
    if write:
        out[base:base + cnt] = np.sort(out[base:base + cnt])
    return cnt


@njit(cache=True, parallel=True)
def _cell_pairs(dim, x, r, skin, lo, inv, ncell):
    """Sorted pairs (i<j) within ``r_i + r_j + skin`` by a cell list (cells >= the cutoff)."""
    n = x.shape[0]
    cid = _cell_index(dim, x, lo, inv, ncell)
    ntot = 1
    for a in range(dim):
        ntot *= ncell[a]
    order = np.argsort(cid, kind="mergesort")
    start = np.zeros(ntot + 1, np.int64)
    for p in range(n):
        start[cid[p] + 1] += 1
    for c in range(ntot):
        start[c + 1] += start[c]
    counts = np.zeros(n, np.int64)
    dummy = np.zeros(1, np.int64)
    for i in prange(n):
        counts[i] = _scan(i, dim, x, r, skin, cid, ncell, start, order, dummy, 0, False)
    offs = np.zeros(n + 1, np.int64)
    for p in range(n):
        offs[p + 1] = offs[p] + counts[p]
    out_j = np.empty(offs[n], np.int64)
    for i in prange(n):
        _scan(i, dim, x, r, skin, cid, ncell, start, order, out_j, offs[i], True)
    out_i = np.empty(offs[n], np.int64)
    for p in range(n):
        out_i[offs[p]:offs[p + 1]] = p
    return out_i, out_j


@njit(cache=True)
def _merge_history(old_i, old_j, old_s, new_i, new_j, new_s):
    """Copy the shear of every old pair still listed into ``new_s`` (both lists sorted)."""
    a = 0
    mo = old_i.shape[0]
    for b in range(new_i.shape[0]):
        while a < mo and (old_i[a] < new_i[b] or (old_i[a] == new_i[b] and old_j[a] < new_j[b])):
            a += 1
        if a < mo and old_i[a] == new_i[b] and old_j[a] == new_j[b]:
            for c in range(new_s.shape[1]):
                new_s[b, c] = old_s[a, c]


@njit(cache=True)
def _csr(n, pi, pj):
    """Per-particle pair lists: ``istart`` (pairs are sorted by ``i``, so the pairs where ``p`` is
    ``i`` are ``istart[p]:istart[p+1]``) and a CSR list ``jstart, jidx`` of the pairs where ``p``
    is ``j``, in increasing pair order."""
    istart = np.zeros(n + 1, np.int64)
    jstart = np.zeros(n + 1, np.int64)
    for k in range(pi.shape[0]):
        istart[pi[k] + 1] += 1
        jstart[pj[k] + 1] += 1
    for p in range(n):
        istart[p + 1] += istart[p]
        jstart[p + 1] += jstart[p]
    fill = jstart[:-1].copy()
    jidx = np.empty(pi.shape[0], np.int64)
    for k in range(pi.shape[0]):
        jidx[fill[pj[k]]] = k
        fill[pj[k]] += 1
    return istart, jstart, jidx


def build_pairs(x: np.ndarray, r: np.ndarray, skin: float, method: str) -> tuple[np.ndarray, np.ndarray]:
    """Sorted Verlet pairs ``(i, j)``, ``i < j``, ``|x_j - x_i| < r_i + r_j + skin``.

    Parameters
    ----------
    x : ndarray, shape (N, dim)
    r : ndarray, shape (N,)
    skin : float
        Verlet skin, m.
    method : {"cells", "kdtree"}
    """
    n, dim = x.shape
    if n < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    rmax = float(r.max())
    cut = 2.0 * rmax + skin
    if method == "kdtree":
        # an unbalanced, non-compact tree builds 2x faster and finds the same pairs
        tree = cKDTree(x, balanced_tree=False, compact_nodes=False)
        p = tree.query_pairs(cut, output_type="ndarray").astype(np.int64)
        if len(p) == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        pi, pj = p[:, 0], p[:, 1]
        d2 = np.sum((x[pj] - x[pi]) ** 2, axis=1)
        c = r[pi] + r[pj] + skin
        keep = d2 < c * c
        pi, pj = pi[keep], pj[keep]
        # query_pairs gives i < j; one argsort of the unique key i*n + j is the (i, j) order
        order = np.argsort(pi * n + pj)
        return np.ascontiguousarray(pi[order]), np.ascontiguousarray(pj[order])
    lo = x.min(axis=0)
    span = np.maximum(x.max(axis=0) - lo, cut)
    ncell = np.maximum(np.floor(span / cut).astype(np.int64), 1)
    # keep the cell count bounded for very sparse clouds
    while np.prod(ncell.astype(float)) > 8.0 * n + 64:
        ncell = np.maximum(ncell // 2, 1)
    inv = ncell / span
    return _cell_pairs(dim, x, r, float(skin), lo, inv.astype(np.float64), ncell)


def wall_candidates(x: np.ndarray, r: np.ndarray, box: np.ndarray, skin: float) -> np.ndarray:
    """Indices of particles within ``r + skin`` of any wall, sorted, int64."""
    near = np.zeros(len(r), bool)
    for a in range(x.shape[1]):
        near |= x[:, a] - box[a, 0] < r + skin
        near |= box[a, 1] - x[:, a] < r + skin
    return np.flatnonzero(near).astype(np.int64)


def csr(n: int, pi: np.ndarray, pj: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gather lists ``(istart, jstart, jidx)`` (see :func:`_csr`)."""
    return _csr(n, pi, pj)


def merge_history(old_i, old_j, old_s, new_i, new_j) -> np.ndarray:
    """Shear array for the new pair list, carrying over the old pairs' springs."""
    new_s = np.zeros((len(new_i), old_s.shape[1]))
    if len(old_i) and len(new_i):
        _merge_history(old_i, old_j, old_s, new_i, new_j, new_s)
    return new_s
