"""Verlet neighbour list with per-particle skins: pairs ``i < j`` with ``|x_j - x_i| < r_i + r_j + h_i + h_j``.

``h_i`` is particle ``i``'s half skin (the base one, or more for the few particles that move:
:meth:`.state.DEMState._list_due`). The list is rebuilt only when some particle has moved more
than its own ``h_i`` since the last build, so no contact can be missed in between. Two builders
give the same sorted list: a numba cell list (``"cells"``) and scipy's ``cKDTree.query_pairs``
(``"kdtree"``). Contact history (the tangential springs) is carried across rebuilds by a sorted
merge on ``(i, j)``. The per-particle CSR list used to gather pair forces deterministically is
built here too."""

from __future__ import annotations

import types

import numpy as np
from numba import njit, prange
from scipy.spatial import cKDTree

NEIGHBOUR_METHODS = ("cells", "kdtree")


@njit(cache=True)
def _bounds(x):
    """Per-axis min and max of ``x`` (N, dim) in one pass (numpy's axis-0 reductions of an
    (N, 2) array take a millisecond at 32k)."""
    lo = x[0].copy()
    hi = x[0].copy()
    for p in range(1, x.shape[0]):
        for a in range(x.shape[1]):
            lo[a] = min(lo[a], x[p, a])
            hi[a] = max(hi[a], x[p, a])
    return lo, hi


@njit(cache=True)
def _bin(dim, x, lo, inv, ncell):
    """Counting sort of the particles into cells: (cell of each particle, CSR ``start``, ``order``)."""
    n = x.shape[0]
    ntot = 1
    for a in range(dim):
        ntot *= ncell[a]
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
    start = np.zeros(ntot + 1, np.int64)
    for p in range(n):
        start[cid[p] + 1] += 1
    for c in range(ntot):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for p in range(n):
        order[fill[cid[p]]] = p
        fill[cid[p]] += 1
    return cid, start, order


@njit(cache=True, inline="always")
def _sort_run(out, base, cnt):
    """Insertion sort of ``out[base:base + cnt]`` (a few entries)."""
    for a in range(base + 1, base + cnt):
        v = out[a]
        b = a
        while b > base and out[b - 1] > v:
            out[b] = out[b - 1]
            b -= 1
        out[b] = v


@njit(cache=True)
def _scan_2d(i, x, ri, cid, ncell, start, order, xs, rs, ws, out, base):
    """Neighbours ``j > i`` of particle ``i`` in the 3x3 cells around it, written sorted to
    ``out[base:base + count]``; returns the count.

    ``ri`` is ``r_i + h_i`` (radius plus half skin); ``xs``, ``rs``, ``ws`` are the positions,
    the ``r_j + h_j`` and the wide flags in cell order (``xs[q] = x[order[q]]``), so the scan
    reads memory in sequence (the three cells of a row are one run); wide particles are left to
    :func:`_wide_pairs`. Every candidate is written and kept or overwritten without a branch,
    and the short run is sorted at the end (``out`` has room for every candidate). Unsigned
    indices: no wraparound code.
    """
    c = cid[i]
    q1 = c % ncell[1]
    q0 = c // ncell[1]
    lo1 = max(q1 - 1, 0)
    hi1 = min(q1 + 1, ncell[1] - 1) + 1
    xi0 = x[i, 0]
    xi1 = x[i, 1]
    cnt = 0
    for c0 in range(max(q0 - 1, 0), min(q0 + 1, ncell[0] - 1) + 1):
        cc = c0 * ncell[1]
        for q in range(np.uint64(start[cc + lo1]), np.uint64(start[cc + hi1])):
            j = order[q]
            d0 = xs[q, 0] - xi0
            d1 = xs[q, 1] - xi1
            cut = ri + rs[q]
            out[np.uint64(base + cnt)] = j
            cnt += 1 if (j > i) & (d0 * d0 + d1 * d1 < cut * cut) & (ws[q] == 0) else 0
    _sort_run(out, base, cnt)
    return cnt


@njit(cache=True)
def _scan_3d(i, x, ri, cid, ncell, start, order, xs, rs, ws, out, base):
    """3D case of :func:`_scan_2d` (3x3 runs of three cells)."""
    c = cid[i]
    n2 = ncell[2]
    q2 = c % n2
    c //= n2
    q1 = c % ncell[1]
    q0 = c // ncell[1]
    lo2 = max(q2 - 1, 0)
    hi2 = min(q2 + 1, n2 - 1) + 1
    xi0 = x[i, 0]
    xi1 = x[i, 1]
    xi2 = x[i, 2]
    cnt = 0
    for c0 in range(max(q0 - 1, 0), min(q0 + 1, ncell[0] - 1) + 1):
        for c1 in range(max(q1 - 1, 0), min(q1 + 1, ncell[1] - 1) + 1):
            cc = (c0 * ncell[1] + c1) * n2
            for q in range(np.uint64(start[cc + lo2]), np.uint64(start[cc + hi2])):
                j = order[q]
                d0 = xs[q, 0] - xi0
                d1 = xs[q, 1] - xi1
                d2 = xs[q, 2] - xi2
                cut = ri + rs[q]
                out[np.uint64(base + cnt)] = j
                cnt += 1 if (j > i) & (d0 * d0 + d1 * d1 + d2 * d2 < cut * cut) & (ws[q] == 0) else 0
    _sort_run(out, base, cnt)
    return cnt


@njit(cache=True)
def _capacity(i, dim, cid, ncell, start):
    """Particles in the 3^dim cells around particle ``i``: a bound on its neighbour count."""
    c = cid[i]
    n2 = ncell[2] if dim == 3 else 1
    q2 = c % n2
    c //= n2
    q1 = c % ncell[1]
    q0 = c // ncell[1]
    cap = 0
    for c0 in range(max(q0 - 1, 0), min(q0 + 1, ncell[0] - 1) + 1):
        for c1 in range(max(q1 - 1, 0), min(q1 + 1, ncell[1] - 1) + 1):
            cc = (c0 * ncell[1] + c1) * n2
            cap += start[cc + min(q2 + 1, n2 - 1) + 1] - start[cc + max(q2 - 1, 0)]
    return cap


@njit(cache=True)
def _cell_range(c, dim, ncell, k):
    """Cell coordinates of flat cell ``c`` and the ranges ``[lo, hi)`` of the cells within ``k``
    of it along each axis (the third axis a single cell in 2D)."""
    n2 = ncell[2] if dim == 3 else 1
    q2 = c % n2
    c //= n2
    q1 = c % ncell[1]
    q0 = c // ncell[1]
    return (max(q0 - k, 0), min(q0 + k, ncell[0] - 1) + 1, max(q1 - k, 0), min(q1 + k, ncell[1] - 1) + 1,
            max(q2 - k, 0), min(q2 + k, n2 - 1) + 1, n2)


@njit(cache=True, parallel=True)
def _wide_pairs(dim, x, hr, wide, widx, kreach, cid, ncell, start, order):
    """Pairs with a wide particle (a half skin above the base one), sorted by ``(i, j)``.

    Each wide particle ``w`` scans the cells within ``kreach`` of its own (enough to reach
    ``hr_w + max hr``) for every other particle ``j`` with ``|x_j - x_w| < hr_w + hr_j``; a pair
    of two wide particles is kept from the scan of the smaller index only.
    """
    n = x.shape[0]
    nw = widx.shape[0]
    slot = np.zeros(nw + 1, np.int64)
    for t in prange(nw):
        a0, a1, b0, b1, c0, c1, n2 = _cell_range(cid[widx[t]], dim, ncell, kreach[t])
        cap = 0
        for u in range(a0, a1):
            for v in range(b0, b1):
                cc = (u * ncell[1] + v) * n2
                cap += start[cc + c1] - start[cc + c0]
        slot[t + 1] = cap
    for t in range(nw):
        slot[t + 1] += slot[t]
    key = np.empty(slot[nw], np.int64)
    cnt = np.zeros(nw, np.int64)
    for t in prange(nw):
        w = widx[t]
        a0, a1, b0, b1, c0, c1, n2 = _cell_range(cid[w], dim, ncell, kreach[t])
        m = slot[t]
        for u in range(a0, a1):
            for v in range(b0, b1):
                cc = (u * ncell[1] + v) * n2
                for q in range(start[cc + c0], start[cc + c1]):
                    j = order[q]
                    if j == w or (wide[j] and j < w):
                        continue
                    d2 = 0.0
                    for a in range(dim):
                        dd = x[j, a] - x[w, a]
                        d2 += dd * dd
                    cut = hr[w] + hr[j]
                    if d2 < cut * cut:
                        key[m] = min(w, j) * n + max(w, j)
                        m += 1
        cnt[t] = m - slot[t]
    tot = 0
    for t in range(nw):
        tot += cnt[t]
    keys = np.empty(tot, np.int64)
    o = 0
    for t in range(nw):
        for k in range(cnt[t]):
            keys[o] = key[slot[t] + k]
            o += 1
    keys.sort()
    return keys // n, keys % n


def _serial_twin(kernel, **options):
    """A serial (``parallel=False``) compile of ``kernel``'s Python function under its own name, so
    that numba caches the two apart (its cache files are named by the function's qualname)."""
    f = kernel.py_func
    g = types.FunctionType(f.__code__, f.__globals__, f.__name__ + "_serial", f.__defaults__, f.__closure__)
    g.__qualname__ = f.__qualname__ + "_serial"
    g.__doc__ = f.__doc__
    return njit(cache=True, **options)(g)


#: :func:`_wide_pairs` without threads (``prange`` runs as ``range``).
_wide_pairs_serial = _serial_twin(_wide_pairs)


def _make_cell_pairs(DIM, PARALLEL):
    """The cell-list pair search for one dimension, threaded or not.

    ``DIM`` and ``PARALLEL`` are compile-time constants (closure values, resolved by numba's
    branch pruning before typing): a 2D run does not compile the 3D scan, and a run on one thread
    (every run below ``state.SERIAL_BELOW`` particles) does not compile the threaded search,
    whose parallel lowering costs several seconds of a cold start. Both give the same list.
    """

    @njit(cache=True, parallel=PARALLEL)
    def _cell_pairs(dim, x, hr, wide, widx, kreach, lo, inv, ncell):
        """Sorted pairs (i<j) with ``|x_j - x_i| < hr_i + hr_j`` by a cell list (cells >= the
        largest cutoff between two particles that are not wide).

        ``hr``: radius plus half skin of each particle. One distance pass: each particle that is
        not wide writes its sorted neighbours that are not wide into a slot sized by the occupancy
        of its 3^dim cells; the pairs with a wide particle come from :func:`_wide_pairs`; each
        particle's two sorted runs are then merged into the packed list.
        """
        n = x.shape[0]
        cid, start, order = _bin(dim, x, lo, inv, ncell)
        slot = np.zeros(n + 1, np.int64)
        for i in prange(n):
            slot[i + 1] = 0 if wide[i] else _capacity(i, dim, cid, ncell, start)
        for p in range(n):
            slot[p + 1] += slot[p]
        xs = np.empty((n, dim))
        rs = np.empty(n)
        ws = np.empty(n, np.uint8)
        for q in prange(n):
            p = order[q]
            for a in range(dim):
                xs[q, a] = x[p, a]
            rs[q] = hr[p]
            ws[q] = wide[p]
        buf = np.empty(slot[n], np.int64)
        counts = np.zeros(n, np.int64)
        if DIM == 2:
            for i in prange(n):
                if not wide[i]:
                    counts[i] = _scan_2d(i, x, hr[i], cid, ncell, start, order, xs, rs, ws, buf, slot[i])
        else:
            for i in prange(n):
                if not wide[i]:
                    counts[i] = _scan_3d(i, x, hr[i], cid, ncell, start, order, xs, rs, ws, buf, slot[i])
        if PARALLEL:
            wa, wb = _wide_pairs(dim, x, hr, wide, widx, kreach, cid, ncell, start, order)
        else:
            wa, wb = _wide_pairs_serial(dim, x, hr, wide, widx, kreach, cid, ncell, start, order)
        wst = np.zeros(n + 1, np.int64)
        for t in range(wa.shape[0]):
            wst[wa[t] + 1] += 1
        for p in range(n):
            wst[p + 1] += wst[p]
        offs = np.zeros(n + 1, np.int64)
        for p in range(n):
            offs[p + 1] = offs[p] + counts[p] + (wst[p + 1] - wst[p])
        out_j = np.empty(offs[n], np.int64)
        out_i = np.empty(offs[n], np.int64)
        for i in prange(n):
            b = slot[i]
            e = b + counts[i]
            u = wst[i]
            ue = wst[i + 1]
            o = offs[i]
            while b < e or u < ue:
                if u >= ue or (b < e and buf[b] < wb[u]):
                    out_j[o] = buf[b]
                    b += 1
                else:
                    out_j[o] = wb[u]
                    u += 1
                out_i[o] = i
                o += 1
        return out_i, out_j

    return _cell_pairs


#: The cell-list pair search of each dimension, threaded or not: ``CELL_PAIRS[dim, parallel](dim, ...)``.
CELL_PAIRS = {(d, par): _make_cell_pairs(d, par) for d in (2, 3) for par in (False, True)}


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


def build_pairs(x: np.ndarray, r: np.ndarray, skin: float, method: str,
                half_skins: np.ndarray | None = None, parallel: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Sorted Verlet pairs ``(i, j)``, ``i < j``, ``|x_j - x_i| < r_i + r_j + h_i + h_j``.

    Parameters
    ----------
    x : ndarray, shape (N, dim)
    r : ndarray, shape (N,)
    skin : float
        Base Verlet skin, m: every particle's half skin ``h_i`` is ``skin / 2`` unless
        ``half_skins`` says otherwise.
    method : {"cells", "kdtree"}
    half_skins : ndarray, shape (N,), optional
        Per-particle half skins ``h_i >= skin / 2``, m. The few particles above ``skin / 2``
        ("wide": rattlers given room to move, :class:`.state.DEMState`) are searched apart,
        over as many cells as their reach needs, so the cells stay sized by the base skin.
    parallel : bool
        Whether the cell search is the threaded compile (the same list either way; a
        one-thread run asks for the serial one, which compiles faster).

    Returns
    -------
    pi, pj : ndarray of int64
        The pairs, sorted by ``(i, j)``: the same list for either method.
    """
    n, dim = x.shape
    if n < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    base = 0.5 * float(skin)
    h = np.full(n, base) if half_skins is None else np.maximum(np.asarray(half_skins, np.float64), base)
    hr = r + h
    rmax = float(r.max())
    if method == "kdtree":
        # an unbalanced, non-compact tree builds 2x faster and finds the same pairs
        tree = cKDTree(x, balanced_tree=False, compact_nodes=False)
        p = tree.query_pairs(2.0 * float(hr.max()), output_type="ndarray").astype(np.int64)
        if len(p) == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        pi, pj = p[:, 0], p[:, 1]
        d2 = np.sum((x[pj] - x[pi]) ** 2, axis=1)
        c = hr[pi] + hr[pj]
        keep = d2 < c * c
        pi, pj = pi[keep], pj[keep]
        # query_pairs gives i < j; one argsort of the unique key i*n + j is the (i, j) order
        order = np.argsort(pi * n + pj)
        return np.ascontiguousarray(pi[order]), np.ascontiguousarray(pj[order])
    wide = h > base
    cut = 2.0 * (float(np.max(hr[~wide])) if not np.all(wide) else rmax + base)
    lo, hi = _bounds(x)
    span = np.maximum(hi - lo, cut)
    ncell = np.maximum(np.floor(span / cut).astype(np.int64), 1)
    # keep the cell count bounded for very sparse clouds
    while np.prod(ncell.astype(float)) > 8.0 * n + 64:
        ncell = np.maximum(ncell // 2, 1)
    inv = ncell / span
    widx = np.flatnonzero(wide).astype(np.int64)
    side = float(np.min(span / ncell))
    kreach = np.ceil((hr[widx] + float(hr.max())) / side).astype(np.int64)
    return CELL_PAIRS[dim, bool(parallel)](dim, x, hr, wide.astype(np.uint8), widx, kreach, lo, inv.astype(np.float64), ncell)


def wall_candidates(x: np.ndarray, r: np.ndarray, box: np.ndarray, skin) -> np.ndarray:
    """Indices of particles within ``r + skin`` of any wall, sorted, int64 (``skin``: a float,
    or one margin per particle)."""
    near = np.zeros(len(r), bool)
    for a in range(x.shape[1]):
        near |= x[:, a] - box[a, 0] < r + skin
        near |= box[a, 1] - x[:, a] < r + skin
    return np.flatnonzero(near).astype(np.int64)


def csr(n: int, pi: np.ndarray, pj: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gather lists ``(istart, jstart, jidx)`` (see :func:`_csr`)."""
    return _csr(n, pi, pj)


def merge_history(old_i, old_j, old_s, new_i, new_j) -> np.ndarray:
    """Shear array (M_new, dim) for the new pair list, carrying over the old pairs' springs
    (``old_s``: (M_old, dim), a transposed view allowed)."""
    return merge_history_rows(old_i, old_j, old_s.T, new_i, new_j).T


def merge_history_rows(old_i, old_j, old_sh, new_i, new_j) -> np.ndarray:
    """As :func:`merge_history` with the springs stored one row per component: (dim, M)."""
    new_sh = np.zeros((old_sh.shape[0], len(new_i)))
    if len(old_i) and len(new_i):
        _merge_history(old_i, old_j, old_sh.T, new_i, new_j, new_sh.T)
    return new_sh
