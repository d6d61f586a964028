"""Random non-overlapping assemblies by random sequential addition (RSA) in a box.

Particles are placed largest first at uniformly random positions inside the box (each wholly
inside), a trial being rejected if it overlaps a particle already placed. Every random number
comes from ``numpy.random.default_rng(seed)``, so a seed gives one assembly. RSA jams at a
solid fraction of about 0.547 (2D) and 0.38 (3D), so the loose cloud must be looser than that:
the default initial porosity is 0.6 in 2D and 0.7 in 3D.

The paper's procedure starts from this cloud in every engine that runs it (numba, LAMMPS), so
one seed gives one initial cloud in each.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .errors import SetupError
from .packing import solid_volume
from .spec import PackingSpec

DEFAULT_POROSITY = {2: 0.6, 3: 0.7}
_MAX_TRIALS = 20000


@njit(cache=True)
def _rsa(dim, r, lo, hi, u, start, x, head, nxt, cell, ncell, max_trials):
    """Place particles ``start..`` using trial numbers ``u`` (T, dim) in [0, 1).

    Returns (next particle to place, trials used, failed flag).
    """
    n = r.shape[0]
    t = 0
    p = start
    ci = np.zeros(3, np.int64)
    while p < n:
        placed = False
        for _ in range(max_trials):
            if t >= u.shape[0]:
                return p, t, False
            for a in range(dim):
                x[p, a] = lo[a] + r[p] + u[t, a] * (hi[a] - lo[a] - 2.0 * r[p])
            t += 1
            for a in range(dim):
                q = int((x[p, a] - lo[a]) / cell)
                ci[a] = min(max(q, 0), ncell[a] - 1)
            ok = True
            lo2 = 0
            hi2 = 0
            if dim == 3:
                lo2 = max(ci[2] - 1, 0)
                hi2 = min(ci[2] + 1, ncell[2] - 1)
            for c0 in range(max(ci[0] - 1, 0), min(ci[0] + 1, ncell[0] - 1) + 1):
                for c1 in range(max(ci[1] - 1, 0), min(ci[1] + 1, ncell[1] - 1) + 1):
                    for c2 in range(lo2, hi2 + 1):
                        cc = c0 * ncell[1] + c1
                        if dim == 3:
                            cc = cc * ncell[2] + c2
                        q = head[cc]
                        while q >= 0 and ok:
                            d2 = 0.0
                            for a in range(dim):
                                dd = x[q, a] - x[p, a]
                                d2 += dd * dd
                            s = r[p] + r[q]
                            if d2 < s * s:
                                ok = False
                            q = nxt[q]
            if ok:
                cc = ci[0] * ncell[1] + ci[1]
                if dim == 3:
                    cc = cc * ncell[2] + ci[2]
                nxt[p] = head[cc]
                head[cc] = p
                placed = True
                break
        if not placed:
            return p, t, True
        p += 1
    return p, t, False


def box_for(spec: PackingSpec, radii: np.ndarray) -> np.ndarray:
    """Box ``(dim, 2)`` centred at the origin holding ``radii`` at the initial porosity."""
    dim = spec.dim
    phi = spec.initial_porosity if spec.initial_porosity is not None else DEFAULT_POROSITY[dim]
    solid = solid_volume(radii, dim)
    aspect = np.ones(dim) if spec.aspect is None else np.asarray(spec.aspect, float)
    if aspect.shape != (dim,) or np.any(aspect <= 0):
        raise SetupError(f"aspect = {spec.aspect!r} needs {dim} positive side ratios")
    s = (solid / (1.0 - phi) / np.prod(aspect)) ** (1.0 / dim)
    L = s * aspect
    if np.any(L < 2.0 * radii.max()):
        raise SetupError(f"the box {L.tolist()} m is smaller than the largest particle; use more particles")
    return np.stack([-0.5 * L, 0.5 * L], axis=1)


def random_assembly(spec: PackingSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Radii, positions and box of a random non-overlapping cloud from ``spec.seed``.

    Returns
    -------
    positions : ndarray, shape (N, dim)
    radii : ndarray, shape (N,)
        Particles are placed largest first, then renumbered in cell-row order (neighbours
        close in memory: the force loops run about twice as fast).
    box : ndarray, shape (dim, 2)

    Raises
    ------
    SetupError
        If a particle cannot be placed (the initial porosity is too low for RSA).
    """
    rng = np.random.default_rng(spec.seed)
    radii = np.sort(spec.radius.sample(spec.n, rng))[::-1].copy()
    box = box_for(spec, radii)
    dim = spec.dim
    cell = 2.0 * float(radii.max())
    L = box[:, 1] - box[:, 0]
    ncell = np.maximum(np.floor(L / cell).astype(np.int64), 1)
    cell = float(np.max(L / ncell))
    ncell = np.maximum(np.ceil(L / cell).astype(np.int64), 1)
    head = np.full(int(np.prod(ncell)), -1, np.int64)
    nxt = np.full(spec.n, -1, np.int64)
    x = np.zeros((spec.n, dim))
    p = 0
    while p < spec.n:
        u = rng.random((max(4 * (spec.n - p), 1024), dim))
        p, _, failed = _rsa(dim, radii, box[:, 0].copy(), box[:, 1].copy(), u, p, x, head, nxt, cell,
                            ncell, _MAX_TRIALS)
        if failed:
            raise SetupError(
                f"could not place particle {p} of {spec.n} without overlap at initial_porosity = "
                f"{spec.initial_porosity or DEFAULT_POROSITY[dim]}; use a larger initial_porosity")
    order = spatial_order(x, box, cell)
    return x[order], radii[order], box


def spatial_order(x: np.ndarray, box: np.ndarray, cell: float) -> np.ndarray:
    """Permutation sorting particles by cell rows (last axis slowest), for memory locality."""
    c = np.floor((x - box[:, 0]) / cell).astype(np.int64)
    # lexsort: the last key is the primary one
    return np.lexsort([x[:, 0]] + [c[:, a] for a in range(1, x.shape[1])])
