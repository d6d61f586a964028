"""Slow, obviously correct references for the vectorised parts of the linear engine.

Each function is the per-contact Python loop over a ``{(i, j): shear}`` dict that the vectorised
code in :mod:`simulators.linear.equilibrate` replaced (the code of that module before issue 17),
or, :func:`held_full_rounds`, the stability filter as it was before it re-checked only the
particles next to the last round's removals.
"""

from __future__ import annotations

import numpy as np

from simulators.contacts import box_overlaps, overlapping_pairs
from simulators.linear.network import ContactNetwork


def history_dict(hist) -> dict:
    """A :class:`~simulators.linear.equilibrate.ShearHistory` as ``{(i, j): shear}``."""
    return {(int(k // hist.n), int(k % hist.n)): hist.values[m].copy() for m, k in enumerate(hist.keys)}


def turned_shear(i, j, normals, shear_map: dict) -> np.ndarray:
    """Stored shear of each contact ``(i[m], j[m])`` turned into the plane normal to
    ``normals[m]``, its magnitude kept; zero for a pair not in ``shear_map``. Shape (M, dim)."""
    sh = np.zeros_like(normals)
    for m, key in enumerate(zip(i.tolist(), j.tolist())):
        s = shear_map.get(key)
        if s is not None:
            n = normals[m]
            sh[m] = s - np.dot(s, n) * n
            old, new = np.linalg.norm(s), np.linalg.norm(sh[m])
            if new > 0:
                sh[m] *= old / new
    return sh


def state_network(x, r, box, kn, kw, hist) -> ContactNetwork:
    """The contact network of positions ``x`` with the history ``hist``, by a per-contact loop."""
    i, j = overlapping_pairs(x, r)
    d = x[j] - x[i]
    dist = np.linalg.norm(d, axis=1)
    n = d / dist[:, None]
    fn = kn * (r[i] + r[j] - dist)
    sh = turned_shear(i, j, n, history_dict(hist))
    wov = box_overlaps(x, r, box)
    p, w = np.nonzero(wov > 0)
    return ContactNetwork(x, r, i, j, d, fn, sh, p.astype(np.int64), w.astype(np.int64),
                          kw * wov[p, w], box[:, 1] - box[:, 0], False)


def capped_shear(fs, fn, friction) -> np.ndarray:
    """Coulomb cap of each shear force, contact by contact (a zero cap keeps the force)."""
    out = np.array(fs, float)
    for m in range(len(out)):
        lim = friction * max(fn[m], 0.0)
        mag = np.linalg.norm(out[m])
        if mag > lim > 0:
            out[m] = out[m] * (lim / mag)
    return out


def updated_dict(shear_map: dict, i, j, values) -> dict:
    """``shear_map`` with pairs ``(i[m], j[m])`` set to ``values[m]`` (later pairs win)."""
    out = dict(shear_map)
    for m, key in enumerate(zip(np.asarray(i).tolist(), np.asarray(j).tolist())):
        out[key] = np.array(values[m], float)
    return out


def held_full_rounds(net: ContactNetwork, kn: float, ks: float, kw: float, geometric: bool = True):
    """Which particles the stability filter keeps, every round re-checking every particle's
    block (:func:`simulators.linear.stability.held_subset` before its incremental rounds)."""
    from simulators.linear.stability import TOL, _local_blocks, rotation_basis

    keep = np.ones(net.n, bool)
    kmax = max(kn, ks, kw if not net.periodic else 0.0)
    while True:
        contacts = keep[net.i] & keep[net.j]
        walls = keep[net.wall_p]
        basis, floating = rotation_basis(net, contacts, ks)
        K = _local_blocks(net, contacts, walls, kn, ks, kw, basis, floating, geometric, kmax)
        bad = keep & (np.linalg.eigvalsh(K)[:, 0] < kmax * TOL * 1e3)
        if not bad.any():
            return keep
        keep &= ~bad
