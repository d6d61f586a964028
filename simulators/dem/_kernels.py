"""Numba kernels of one DEM time step: linear contacts, walls, servo, local damping, leapfrog.

Contact law (linear spring model as in PFC's ``linear`` model and YADE's ``FrictPhys``)
---------------------------------------------------------------------------------------
For a pair ``i < j`` with branch ``d = x_j - x_i``, normal ``n = d/|d|`` and overlap
``delta = r_i + r_j - |d|`` (contact only while ``delta > 0``):

* normal force on ``j``: ``Fn = Kn * delta`` along ``+n`` (compression only);
* contact arms ``a_i = r_i - delta/2``, ``a_j = r_j - delta/2``; relative velocity of the
  contact point of ``j`` with respect to that of ``i``:
  ``v_c = v_j - v_i - (a_j w_j + a_i w_i) x n``, tangential part ``v_t = v_c - (v_c.n) n``;
* incremental shear spring: the stored shear force ``Fs`` is first projected onto the new
  tangent plane (magnitude kept: rotation with the contact plane), then
  ``Fs <- Fs - Ks v_t dt`` and capped at the Coulomb limit ``|Fs| <= mu Fn``;
* force on ``j``: ``Fn n + Fs``; on ``i`` the opposite; torques ``-a_i n x Fs`` on ``i`` and
  ``-a_j n x Fs`` on ``j``.

In 2D the tangent plane is the line of ``t = (-n_y, n_x)``, so the spring is stored as the
scalar ``s`` with ``Fs = s t``: the rotation with the contact plane is then exact by
construction (no projection, no rescaling), the increment is ``s <- s - Ks (v_c . t) dt``, the
cap a clamp ``|s| <= mu Fn``, and the torques are ``-a_i s`` and ``-a_j s``. This is the same law
as the projected vector (they differ only if the contact turned by more than 90 degrees in one
step) without its square root, divisions and projection: the vectorised 2D loop costs 7.9 ns a
pair instead of 12.8 (``docs/dem.md``).

Walls are rigid, frictionless and axis-aligned: a particle overlapping wall ``w = 2a + s`` by
``r - (x_a - lo_a)`` (``s = 0``) or ``r - (hi_a - x_a)`` (``s = 1``) feels ``Kw * overlap``
along the inward normal.

Local non-viscous damping (PFC, YADE): each component of the resultant force and moment is
reduced by ``alpha |F_k| sign(v_k)``. Integration is the leapfrog (velocity at half steps):
``v <- v + F_damped/m dt``, ``x <- x + v dt``.

Determinism: pair forces are computed in a ``prange`` over pairs into per-pair arrays, then
gathered per particle over fixed lists (pairs sorted by ``i``: ``istart[p]:istart[p+1]``; a CSR
list ``jstart, jidx`` for the ``j`` role), so no two threads write the same memory and the
summation order is fixed:
results are bitwise identical for any thread count. Wall forces are summed serially.

Speed: the pairs are processed in chunks of ``CHUNK``: their inputs are first gathered into the
rows of a buffer of one chunk (structure of arrays, :func:`gather_rows`; each thread has its own,
so it stays in L1/L2 and is never written back to memory), then the contact law runs as a
branch-free loop (selects in place of the branches), which LLVM vectorises
(AVX2: four pairs per instruction; inside a ``prange`` body numba marks the arrays ``noalias``,
so no run-time overlap checks are needed). The 3D Coulomb cap (a square root and a division per
pair, needed by few) is applied afterwards to the chunks that have a sliding pair; the 2D cap is
a clamp, done in line.

Particle records: the kernels take the moving state as one array ``P`` of shape (N, 5) in 2D
(``x0 x1 v0 v1 w``, spin about z) and (N, 9) in 3D (``x0-2 v0-2 w0-2``), so the gather of a pair
loads one or two cache lines per particle rather than one per array (:func:`record_columns`;
``DEMState.x``, ``v``, ``w`` are views of it). Every kernel takes ``dim`` at run time, so one
compiled version serves both dimensions. The two hot loops (pair
forces, gather + integration) dispatch to a 2D and a 3D loop without run-time ``dim`` branches,
and index with unsigned integers so numba emits no negative-index wraparound code; both leave
the arithmetic, and so every result, bitwise unchanged.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

# flags[0] set by the run kernel (RUN)
ST_REBUILD = 1
ST_WALLS = 2

# wall modes
WALL_FIXED = 0
WALL_VELOCITY = 1
WALL_SERVO = 2


#: pairs per work item of a thread: the gather buffer of one chunk stays in L1/L2 between the
#: gather and the vectorised contact loop
CHUNK = 256


def layout(dim: int) -> tuple[int, int, int]:
    """Rows of the per-pair arrays in ``dim``: radii ``g``, shear springs ``sh``, output ``po``.

    ``g``: ``ri rj`` of every pair, written at each list build (:func:`fill_radii`).
    ``sh``: the scalar ``s`` of ``Fs = s t`` in 2D, the vector ``Fs`` in 3D.
    ``po``: forces on ``j`` (``dim`` rows), torques on ``i`` and on ``j`` (``nrot`` rows each),
    normal force magnitude (last row, :func:`fn_row`).
    """
    return (2, 1, 5) if dim == 2 else (2, 3, 10)


def gather_rows(dim: int) -> int:
    """Rows of a thread's gather buffer (one chunk of ``CHUNK`` pairs, refilled every step):
    2D ``d0 d1 dv0 dv1 wi wj``; 3D ``d0-2 dv0-2 wi0-2 wj0-2`` (branch, relative velocity and
    both spins of each pair)."""
    return 6 if dim == 2 else 12


def fill_radii(g: np.ndarray, r: np.ndarray, pi: np.ndarray, pj: np.ndarray) -> None:
    """Write the radii rows ``g`` of the pairs (constant between list builds)."""
    g[0] = r[pi]
    g[1] = r[pj]


def record_columns(dim: int) -> tuple[slice, slice, slice]:
    """Columns of the particle record ``P`` holding positions, velocities and spins in ``dim``."""
    return (slice(0, 2), slice(2, 4), slice(4, 5)) if dim == 2 else (slice(0, 3), slice(3, 6), slice(6, 9))


def fn_row(dim: int) -> int:
    """Row of ``po`` holding the normal force magnitude."""
    return layout(dim)[2] - 1


def _pair_forces(dim, dt, P, pi, pj, g, sh, po, kn, ks, mu, nthreads=None):
    """Contact forces of every Verlet pair (see the module docstring) into ``po``.

    ``P`` holds the particle records (:func:`record_columns`); ``g`` the pairs' radii, ``sh``
    the shear springs and ``po`` the output, each of shape ``(rows, M)`` with the rows of
    :func:`layout`. ``nthreads``: the work is split into that many runs of chunks, one per
    thread (default: numba's current thread count). Dispatches in Python, so that only the
    kernel of ``dim`` is compiled.
    """
    if nthreads is None:
        import numba

        nthreads = numba.get_num_threads()
    (_pair_forces_2d if dim == 2 else _pair_forces_3d)(dt, P, pi, pj, g, sh, po, kn, ks, mu, int(nthreads))


@njit(cache=True, parallel=True, error_model="numpy")
def _pair_forces_2d(dt, P, pi, pj, g, sh, po, kn, ks, mu, nthreads):
    """2D: per chunk of pairs, gather (indirect loads) then the vectorised contact law.

    Each of ``nthreads`` work items (one a thread: numba's thread count is not readable from
    cached code) takes an equal run of chunks and its own gather buffer. ``error_model="numpy"``
    here too: the inlined law takes its caller's error model, and a discarded lane may divide
    0 by 0.
    """
    m = pi.shape[0]
    nch = (m + CHUNK - 1) // CHUNK
    nt = max(min(nthreads, nch), 1)
    bufs = np.empty((nt, 6, CHUNK))  # allocated outside the loop: numba then marks it noalias
    for t in prange(nt):
        for c in range(t * nch // nt, (t + 1) * nch // nt):
            k0 = c * CHUNK
            k1 = min(k0 + CHUNK, m)
            _gather_2d(P, pi, pj, bufs, t, k0, k1)
            _contact_2d(dt, bufs, t, g, sh[0], po, kn, ks, mu, k0, k1)


@njit(cache=True, parallel=True, error_model="numpy")
def _pair_forces_3d(dt, P, pi, pj, g, sh, po, kn, ks, mu, nthreads):
    """3D case of :func:`_pair_forces_2d`."""
    m = pi.shape[0]
    nch = (m + CHUNK - 1) // CHUNK
    nt = max(min(nthreads, nch), 1)
    bufs = np.empty((nt, 12, CHUNK))  # allocated outside the loop: numba then marks it noalias
    for t in prange(nt):
        for c in range(t * nch // nt, (t + 1) * nch // nt):
            k0 = c * CHUNK
            k1 = min(k0 + CHUNK, m)
            _gather_3d(P, pi, pj, bufs, t, k0, k1)
            if _contact_3d(dt, bufs, t, g, sh, po, kn, ks, mu, k0, k1) > 0:
                _slide_3d(bufs, t, g, sh, po, mu, k0, k1)


@njit(cache=True, inline="always")
def _gather_2d(P, pi, pj, b, t, k0, k1):
    """Copy what pairs ``k0:k1`` need from both particles into columns ``0:k1-k0`` of thread
    ``t``'s buffer ``b[t]`` (``b``: shape (threads, :func:`gather_rows`, ``CHUNK``); indexed
    whole, not through a view of ``b[t]``, which would lose numba's no-alias mark and with it
    the vectorisation of the 3D law)."""
    # unsigned: numba then emits no negative-index wraparound branch, which blocks vectorisation
    base = np.uint64(k0)
    for q in range(np.uint64(k1) - base):
        k = base + q
        i = np.uint64(pi[k])
        j = np.uint64(pj[k])
        b[t, 0, q] = P[j, 0] - P[i, 0]
        b[t, 1, q] = P[j, 1] - P[i, 1]
        b[t, 2, q] = P[j, 2] - P[i, 2]
        b[t, 3, q] = P[j, 3] - P[i, 3]
        b[t, 4, q] = P[i, 4]
        b[t, 5, q] = P[j, 4]


@njit(cache=True, inline="always")
def _gather_3d(P, pi, pj, b, t, k0, k1):
    """3D case of :func:`_gather_2d`."""
    # unsigned: numba then emits no negative-index wraparound branch, which blocks vectorisation
    base = np.uint64(k0)
    for q in range(np.uint64(k1) - base):
        k = base + q
        i = np.uint64(pi[k])
        j = np.uint64(pj[k])
        for c in range(6):
            b[t, c, q] = P[j, c] - P[i, c]
        for c in range(3):
            b[t, 6 + c, q] = P[i, 6 + c]
            b[t, 9 + c, q] = P[j, 6 + c]


@njit(cache=True, inline="always", error_model="numpy")
def _contact_2d(dt, b, t, g, st, po, kn, ks, mu, k0, k1):
    """The 2D contact law on pairs ``k0:k1``: branch-free, so LLVM vectorises it (AVX2: 4 pairs).

    ``b[t]`` is the chunk's gather buffer (pair ``k`` in column ``k - k0``), ``g`` the radii rows;
    ``st`` holds the scalar shear springs (``Fs = s t``, ``t = (-n_y, n_x)``). Every quantity is
    computed for every pair and the branches of the law become selects; a pair out of contact
    gets zero everywhere. ``error_model="numpy"``: a 0/0 of a discarded lane is a NaN, not an
    exception.
    """
    kdt = ks * dt
    d0a, d1a, dv0a, dv1a = b[t, 0], b[t, 1], b[t, 2], b[t, 3]
    wia, wja, ria, rja = b[t, 4], b[t, 5], g[0], g[1]
    f0a, f1a, tia, tja, fna = po[0], po[1], po[2], po[3], po[4]
    # unsigned: numba then emits no negative-index wraparound branch, which blocks vectorisation
    base = np.uint64(k0)
    for q in range(np.uint64(k1) - base):
        k = base + q
        d0 = d0a[q]
        d1 = d1a[q]
        dist2 = d0 * d0 + d1 * d1
        ri = ria[k]
        rj = rja[k]
        rs = ri + rj
        touch = dist2 < rs * rs
        dist = np.sqrt(dist2)
        inv = 1.0 / dist
        ov = rs - dist
        n0 = d0 * inv
        n1 = d1 * inv
        ai = ri - 0.5 * ov
        aj = rj - 0.5 * ov
        # tangential relative velocity of the contact points, v_c . t, with
        # v_c = v_j - v_i - (aj wj + ai wi) z x n  and  (z x n) . t = 1
        vt = (dv1a[q] * n0 - dv0a[q] * n1) - (aj * wja[q] + ai * wia[q])
        fn = kn * ov
        lim = mu * fn
        s = min(max(st[k] - kdt * vt, -lim), lim)
        st[k] = s if touch else 0.0
        f0a[k] = fn * n0 - s * n1 if touch else 0.0
        f1a[k] = fn * n1 + s * n0 if touch else 0.0
        tia[k] = -ai * s if touch else 0.0
        tja[k] = -aj * s if touch else 0.0
        fna[k] = fn if touch else 0.0


@njit(cache=True, inline="always", error_model="numpy")
def _contact_3d(dt, b, t, g, sh, po, kn, ks, mu, k0, k1):
    """3D contact law on pairs ``k0:k1`` (as :func:`_contact_2d`, with the shear force a vector).

    The Coulomb cap (a square root and a division per pair, needed by few) is left to
    :func:`_slide_3d`: this loop writes every contact as sticking and returns how many slide.
    """
    kdt = ks * dt
    nslide = 0
    # unsigned: numba then emits no negative-index wraparound branch, which blocks vectorisation
    base = np.uint64(k0)
    for q in range(np.uint64(k1) - base):
        k = base + q
        d0 = b[t, 0, q]
        d1 = b[t, 1, q]
        d2 = b[t, 2, q]
        dist2 = d0 * d0 + d1 * d1 + d2 * d2
        ri = g[0, k]
        rj = g[1, k]
        rs = ri + rj
        touch = dist2 < rs * rs
        dist = np.sqrt(dist2)
        inv = 1.0 / dist
        ov = rs - dist
        n0 = d0 * inv
        n1 = d1 * inv
        n2 = d2 * inv
        ai = ri - 0.5 * ov
        aj = rj - 0.5 * ov
        o0 = aj * b[t, 9, q] + ai * b[t, 6, q]
        o1 = aj * b[t, 10, q] + ai * b[t, 7, q]
        o2 = aj * b[t, 11, q] + ai * b[t, 8, q]
        vc0 = b[t, 3, q] - (o1 * n2 - o2 * n1)
        vc1 = b[t, 4, q] - (o2 * n0 - o0 * n2)
        vc2 = b[t, 5, q] - (o0 * n1 - o1 * n0)
        vn = vc0 * n0 + vc1 * n1 + vc2 * n2
        vt0 = vc0 - vn * n0
        vt1 = vc1 - vn * n1
        vt2 = vc2 - vn * n2
        s0 = sh[0, k]
        s1 = sh[1, k]
        s2 = sh[2, k]
        old2 = s0 * s0 + s1 * s1 + s2 * s2
        sn = s0 * n0 + s1 * n1 + s2 * n2
        t0 = s0 - sn * n0
        t1 = s1 - sn * n1
        t2 = s2 - sn * n2
        new2 = t0 * t0 + t1 * t1 + t2 * t2
        f = np.sqrt(old2 / new2)
        rot = (old2 > 0.0) & (new2 > 0.0)
        s0 = t0 * f if rot else s0
        s1 = t1 * f if rot else s1
        s2 = t2 * f if rot else s2
        s0 -= kdt * vt0
        s1 -= kdt * vt1
        s2 -= kdt * vt2
        fn = kn * ov
        lim = mu * fn
        mag2 = s0 * s0 + s1 * s1 + s2 * s2
        nslide += 1 if touch and mag2 > lim * lim else 0
        c0 = n1 * s2 - n2 * s1
        c1 = n2 * s0 - n0 * s2
        c2 = n0 * s1 - n1 * s0
        sh[0, k] = s0 if touch else 0.0
        sh[1, k] = s1 if touch else 0.0
        sh[2, k] = s2 if touch else 0.0
        po[0, k] = fn * n0 + s0 if touch else 0.0
        po[1, k] = fn * n1 + s1 if touch else 0.0
        po[2, k] = fn * n2 + s2 if touch else 0.0
        po[3, k] = -ai * c0 if touch else 0.0
        po[4, k] = -ai * c1 if touch else 0.0
        po[5, k] = -ai * c2 if touch else 0.0
        po[6, k] = -aj * c0 if touch else 0.0
        po[7, k] = -aj * c1 if touch else 0.0
        po[8, k] = -aj * c2 if touch else 0.0
        po[9, k] = fn if touch else 0.0
    return nslide


@njit(cache=True, inline="always")
def _slide_3d(b, t, g, sh, po, mu, k0, k1):
    """Coulomb cap of pairs ``k0:k1`` after :func:`_contact_3d`: a sliding pair's shear force is
    scaled to ``mu Fn`` and its outputs rewritten (the geometry recomputed with the same
    operations, so the values are bitwise those of a cap applied in line)."""
    base = np.uint64(k0)
    for q in range(np.uint64(k1) - base):
        k = base + q
        fn = po[9, k]
        lim = mu * fn
        s0 = sh[0, k]
        s1 = sh[1, k]
        s2 = sh[2, k]
        mag2 = s0 * s0 + s1 * s1 + s2 * s2
        if mag2 > lim * lim:  # zero for pairs out of contact (their shear is zero)
            d0 = b[t, 0, q]
            d1 = b[t, 1, q]
            d2 = b[t, 2, q]
            dist = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            inv = 1.0 / dist
            ov = (g[0, k] + g[1, k]) - dist
            n0 = d0 * inv
            n1 = d1 * inv
            n2 = d2 * inv
            ai = g[0, k] - 0.5 * ov
            aj = g[1, k] - 0.5 * ov
            cap = lim / np.sqrt(mag2)
            s0 = s0 * cap
            s1 = s1 * cap
            s2 = s2 * cap
            c0 = n1 * s2 - n2 * s1
            c1 = n2 * s0 - n0 * s2
            c2 = n0 * s1 - n1 * s0
            sh[0, k] = s0
            sh[1, k] = s1
            sh[2, k] = s2
            po[0, k] = fn * n0 + s0
            po[1, k] = fn * n1 + s1
            po[2, k] = fn * n2 + s2
            po[3, k] = -ai * c0
            po[4, k] = -ai * c1
            po[5, k] = -ai * c2
            po[6, k] = -aj * c0
            po[7, k] = -aj * c1
            po[8, k] = -aj * c2


@njit(cache=True)
def _wall_forces(dim, x, r, box, wcand, fw, kw, wforce, wcount):
    """Serial: forces of the walls on the candidate particles; totals per wall (N, count).

    ``x``: positions, or the particle records ``P`` (positions are their first ``dim`` columns).
    """
    for q in range(2 * dim):
        wforce[q] = 0.0
        wcount[q] = 0
    for c in range(wcand.shape[0]):
        i = wcand[c]
        for a in range(dim):
            f = 0.0
            ov = r[i] - (x[i, a] - box[a, 0])
            if ov > 0.0:
                f += kw * ov
                wforce[2 * a] += kw * ov
                wcount[2 * a] += 1
            ov = r[i] - (box[a, 1] - x[i, a])
            if ov > 0.0:
                f -= kw * ov
                wforce[2 * a + 1] += kw * ov
                wcount[2 * a + 1] += 1
            fw[i, a] = f


def _integrate(dim, dt, P, minv, iinv, fext, fw, po, istart, jstart, jidx, damping,
               x_ref, lim2, vlim, fnet, flags):
    """Gather the pair forces per particle in a fixed order, damp, and advance (leapfrog).

    ``flags[0]`` is set when a particle ``p`` has moved more than ``sqrt(lim2[p])`` (its half
    skin) since the last list build, ``flags[1]`` when a velocity is NaN or exceeds ``sqrt(vlim)``.
    Dispatches in Python (the run kernel calls the kernel of its dimension directly).
    """
    (_integrate_2d if dim == 2 else _integrate_3d)(dt, P, minv, iinv, fext, fw, po, istart, jstart, jidx,
                                                   damping, x_ref, lim2, vlim, fnet, flags)


@njit(cache=True, parallel=True)
def _integrate_2d(dt, P, minv, iinv, fext, fw, po, istart, jstart, jidx, damping,
                  x_ref, lim2, vlim, fnet, flags):
    """2D case of :func:`_integrate`."""
    for p in prange(np.uint64(P.shape[0])):
        p1 = p + np.uint64(1)
        f0 = fw[p, 0] + fext[p, 0]
        f1 = fw[p, 1] + fext[p, 1]
        t0 = 0.0
        for k in range(np.uint64(istart[p]), np.uint64(istart[p1])):
            f0 -= po[0, k]
            f1 -= po[1, k]
            t0 += po[2, k]
        for q in range(np.uint64(jstart[p]), np.uint64(jstart[p1])):
            k = np.uint64(jidx[q])
            f0 += po[0, k]
            f1 += po[1, k]
            t0 += po[3, k]
        fnet[p, 0] = f0
        fnet[p, 1] = f1
        v0 = P[p, 2]
        v1 = P[p, 3]
        g0 = f0 - damping * abs(f0) * np.sign(v0)
        g1 = f1 - damping * abs(f1) * np.sign(v1)
        mi = minv[p] * dt
        v0 += g0 * mi
        v1 += g1 * mi
        P[p, 2] = v0
        P[p, 3] = v1
        x0 = P[p, 0] + v0 * dt
        x1 = P[p, 1] + v1 * dt
        P[p, 0] = x0
        P[p, 1] = x1
        d0 = x0 - x_ref[p, 0]
        d1 = x1 - x_ref[p, 1]
        dsp = d0 * d0 + d1 * d1
        vv = v0 * v0 + v1 * v1
        w0 = P[p, 4]
        P[p, 4] = w0 + (t0 - damping * abs(t0) * np.sign(w0)) * iinv[p] * dt
        if dsp > lim2[p]:
            flags[0] = 1
        if not (vv <= vlim[p]):
            flags[1] = 1


@njit(cache=True, parallel=True)
def _integrate_3d(dt, P, minv, iinv, fext, fw, po, istart, jstart, jidx, damping,
                  x_ref, lim2, vlim, fnet, flags):
    """3D case of :func:`_integrate`."""
    for p in prange(np.uint64(P.shape[0])):
        p1 = p + np.uint64(1)
        f0 = fw[p, 0] + fext[p, 0]
        f1 = fw[p, 1] + fext[p, 1]
        f2 = fw[p, 2] + fext[p, 2]
        t0 = 0.0
        t1 = 0.0
        t2 = 0.0
        for k in range(np.uint64(istart[p]), np.uint64(istart[p1])):
            f0 -= po[0, k]
            f1 -= po[1, k]
            f2 -= po[2, k]
            t0 += po[3, k]
            t1 += po[4, k]
            t2 += po[5, k]
        for q in range(np.uint64(jstart[p]), np.uint64(jstart[p1])):
            k = np.uint64(jidx[q])
            f0 += po[0, k]
            f1 += po[1, k]
            f2 += po[2, k]
            t0 += po[6, k]
            t1 += po[7, k]
            t2 += po[8, k]
        fnet[p, 0] = f0
        fnet[p, 1] = f1
        fnet[p, 2] = f2
        mi = minv[p] * dt
        v0 = P[p, 3]
        v1 = P[p, 4]
        v2 = P[p, 5]
        v0 += (f0 - damping * abs(f0) * np.sign(v0)) * mi
        v1 += (f1 - damping * abs(f1) * np.sign(v1)) * mi
        v2 += (f2 - damping * abs(f2) * np.sign(v2)) * mi
        P[p, 3] = v0
        P[p, 4] = v1
        P[p, 5] = v2
        x0 = P[p, 0] + v0 * dt
        x1 = P[p, 1] + v1 * dt
        x2 = P[p, 2] + v2 * dt
        P[p, 0] = x0
        P[p, 1] = x1
        P[p, 2] = x2
        d0 = x0 - x_ref[p, 0]
        d1 = x1 - x_ref[p, 1]
        d2 = x2 - x_ref[p, 2]
        dsp = d0 * d0 + d1 * d1 + d2 * d2
        vv = v0 * v0 + v1 * v1 + v2 * v2
        ii = iinv[p] * dt
        w0 = P[p, 6]
        w1 = P[p, 7]
        w2 = P[p, 8]
        P[p, 6] = w0 + (t0 - damping * abs(t0) * np.sign(w0)) * ii
        P[p, 7] = w1 + (t1 - damping * abs(t1) * np.sign(w1)) * ii
        P[p, 8] = w2 + (t2 - damping * abs(t2) * np.sign(w2)) * ii
        if dsp > lim2[p]:
            flags[0] = 1
        if not (vv <= vlim[p]):
            flags[1] = 1


@njit(cache=True)
def _move_walls(dim, dt, box, wall_mode, wall_target, wall_vel, wforce, wcount, kw, gain, vmax, area):
    """Update wall velocities (servo) and positions; ``area[q]`` receives each face area."""
    for q in range(2 * dim):
        a = q // 2
        ar = 1.0
        for b in range(dim):
            if b != a:
                ar *= box[b, 1] - box[b, 0]
        area[q] = ar
    for q in range(2 * dim):
        a = q // 2
        s = q % 2
        mode = wall_mode[q]
        if mode == WALL_FIXED:
            u = 0.0
        elif mode == WALL_VELOCITY:
            u = wall_vel[q]
        else:
            # inward displacement per step closing a fraction `gain` of the force error through
            # the springs of the wall's own contacts (PFC's servo)
            kc = kw * max(wcount[q], 1)
            u = gain * (wall_target[q] * area[q] - wforce[q]) / (kc * dt)
            if u > vmax:
                u = vmax
            elif u < -vmax:
                u = -vmax
            wall_vel[q] = u
        # u is the inward velocity
        if s == 0:
            box[a, 0] += u * dt
        else:
            box[a, 1] -= u * dt


@njit(cache=True, parallel=True)
def _affine(P, dim, old, box):
    """Map every position homothetically from the walls ``old`` (dim, 2) to the walls ``box``
    (``P``: particle records or positions, positions in the first ``dim`` columns)."""
    for p in prange(P.shape[0]):
        for a in range(dim):
            f = (box[a, 1] - box[a, 0]) / (old[a, 1] - old[a, 0])
            P[p, a] = box[a, 0] + (P[p, a] - old[a, 0]) * f


def _make_run(DIM):
    """The step loop for one dimension. ``DIM`` is a compile-time constant (a closure value,
    which numba's branch pruning resolves before typing), so a run compiles only its own
    dimension's force and integration kernels: half the cold-start compile of a 2D run.
    """

    @njit(cache=True)
    def _run(nsteps, dim, dt, P, r, minv, iinv, fext, pi, pj, g, sh, po,
             istart, jstart, jidx, wcand, fw, box, box_ref, x_ref, wall_mode, wall_target, wall_vel, kn, ks, mu,
             kw, damping, gain, vmax, wall_skin, lim2, vlim, fnet, wforce, wcount, area, box_at_force, flags,
             box_built, f_stop, affine_speed, nthreads=1, affine=False):
        """Advance up to ``nsteps`` steps; stop early when a list is due or on blow-up.

        ``nthreads``: the threads the run is on (the pair kernel's work items, one a thread).
        ``affine``: after the walls move, every particle is carried with them homothetically (the
        affine first stage of a compaction, :func:`.procedures.compact`), and so are the
        reference positions ``x_ref`` of the list check, which then sees only the motion that
        is not affine; the affine approach of neighbours is bounded instead by the walls: the
        list is due when a side of the box has shrunk below ``f_stop`` times its length at the
        build (``box_built``), the strain for which ``lim2`` was set (``DEMState._rebuild``).
        The walls' speed cap is then ``vmax`` times ``max(affine_speed * longest side, 1)``,
        evaluated every step (so a trajectory does not depend on where the loop was cut).

        Returns the number of steps done. ``flags[0]``: 1 when the Verlet list is due (a particle
        ``p`` moved more than its half skin ``sqrt(lim2[p])`` since the build), 2 when only the wall
        candidates are (a wall moved ``wall_skin`` since they were chosen); ``flags[1]``: blow-up.
        ``wforce``, ``wcount``, ``box_at_force`` hold the wall forces of the last step and the wall
        positions they were computed at.
        """
        flags[0] = 0
        flags[1] = 0
        done = 0
        old = box.copy()
        for _ in range(nsteps):
            wmove = 0.0
            for a in range(dim):
                for s in range(2):
                    dd = abs(box[a, s] - box_ref[a, s])
                    if dd > wmove:
                        wmove = dd
            if wmove >= wall_skin:
                flags[0] = 2
                break
            if DIM == 2:
                _pair_forces_2d(dt, P, pi, pj, g, sh, po, kn, ks, mu, nthreads)
            else:
                _pair_forces_3d(dt, P, pi, pj, g, sh, po, kn, ks, mu, nthreads)
            _wall_forces(dim, P, r, box, wcand, fw, kw, wforce, wcount)
            for a in range(dim):
                box_at_force[a, 0] = box[a, 0]
                box_at_force[a, 1] = box[a, 1]
            if DIM == 2:
                _integrate_2d(dt, P, minv, iinv, fext, fw, po, istart, jstart, jidx, damping,
                              x_ref, lim2, vlim, fnet, flags)
            else:
                _integrate_3d(dt, P, minv, iinv, fext, fw, po, istart, jstart, jidx, damping,
                              x_ref, lim2, vlim, fnet, flags)
            if affine:
                for a in range(dim):  # by element: a slice copy would compile numba's shape-error text (~5 s)
                    old[a, 0] = box[a, 0]
                    old[a, 1] = box[a, 1]
            vm = vmax
            if affine:
                side = 0.0
                for a in range(dim):
                    side = max(side, box[a, 1] - box[a, 0])
                vm = vmax * max(side * affine_speed, 1.0)
            _move_walls(dim, dt, box, wall_mode, wall_target, wall_vel, wforce, wcount, kw, gain, vm, area)
            if affine:
                _affine(P, dim, old, box)
                _affine(x_ref, dim, old, box)
                for a in range(dim):
                    if box[a, 1] - box[a, 0] < f_stop * (box_built[a, 1] - box_built[a, 0]):
                        flags[0] = ST_REBUILD
            done += 1
            if flags[1] != 0 or flags[0] != 0:
                break
        return done

    return _run


#: The step loop of each dimension, ``RUN[dim](nsteps, dim, ...)`` (see :func:`_make_run`).
RUN = {2: _make_run(2), 3: _make_run(3)}


@njit(cache=True)
def _balance(dim, fnet, po, P, m, inertia):
    """Serial sums: (mean |net force|, mean |contact force| over touching pairs, kinetic energy).

    ``P``: the particle records (:func:`record_columns`: velocities from column ``dim``, spins
    from ``2 dim``).
    """
    n = fnet.shape[0]
    s = 0.0
    ke = 0.0
    for p in range(n):
        q = 0.0
        vv = 0.0
        for c in range(dim):
            q += fnet[p, c] * fnet[p, c]
            vv += P[p, dim + c] * P[p, dim + c]
        s += np.sqrt(q)
        ww = 0.0
        for c in range(2 * dim, P.shape[1]):
            ww += P[p, c] * P[p, c]
        ke += 0.5 * (m[p] * vv + inertia[p] * ww)
    sc = 0.0
    nc = 0
    fnp = po[po.shape[0] - 1]
    for k in range(fnp.shape[0]):
        if fnp[k] > 0.0:
            q = 0.0
            for c in range(dim):
                q += po[c, k] * po[c, k]
            sc += np.sqrt(q)
            nc += 1
    return s / max(n, 1), sc / max(nc, 1), ke
