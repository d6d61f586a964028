"""Static re-equilibration of a packing at new contact stiffnesses (Newton on K).

A retest at stiffnesses far from the compaction ones changes the overlaps by ``fn (1/Kn - 1/Kn0)``.
If that is a sizeable fraction of a radius, the compacted geometry is the wrong one:
contacts close or open. This module finds the static equilibrium at the new ``(Kn, Ks, Kw)``
with every wall holding the confining stress over its current face (``lo`` walls fixed, ``hi``
walls free with the follower load). It takes Newton steps with the tangent stiffness of
:mod:`.assembly` (geometric stiffness and follower coupling included) and detects contacts again
after every step.

Contact law of the residual, the numba engine's: normal force ``Kn * overlap``; the stored shear
force turns with the contact plane, takes the increment ``-Ks`` times the tangential displacement
of the contact point, and is capped at ``friction * fn``. Torques ``-a n x Fs`` with
``a = r - overlap/2``.
"""

from __future__ import annotations

import logging

import numpy as np

from ..contacts import overlapping_pairs
from ..errors import ConvergenceError
from ..packing import Packing
from .assembly import contact_rows, n_dofs, nrot_of, row_values, tangent_basis
from .blocks import assemble_blocks, rigid_modes
from .network import ContactNetwork
from .solve import solve_bordered
from .stability import held_subset

log = logging.getLogger(__name__)


def _state_network(x, r, box, kn, kw, shear_map):
    i, j = overlapping_pairs(x, r)
    d = x[j] - x[i]
    dist = np.linalg.norm(d, axis=1)
    n = d / dist[:, None]
    fn = kn * (r[i] + r[j] - dist)
    sh = np.zeros_like(d)
    for m, key in enumerate(zip(i.tolist(), j.tolist())):
        s = shear_map.get(key)
        if s is not None:
            sh[m] = s - np.dot(s, n[m]) * n[m]  # into the current tangent plane
            old, new = np.linalg.norm(s), np.linalg.norm(sh[m])
            if new > 0:
                sh[m] *= old / new
    dim = x.shape[1]
    wov = np.empty((len(r), 2 * dim))
    for a in range(dim):
        wov[:, 2 * a] = r - (x[:, a] - box[a, 0])
        wov[:, 2 * a + 1] = r - (box[a, 1] - x[:, a])
    p, w = np.nonzero(wov > 0)
    return ContactNetwork(x, r, i, j, d, fn, sh, p.astype(np.int64), w.astype(np.int64),
                          kw * wov[p, w], box[:, 1] - box[:, 0], False)


def _residual(net: ContactNetwork, stress: float) -> np.ndarray:
    """Net generalised force on every DOF (particles, rotations, walls), N or N m."""
    dim, N = net.dim, net.n
    nr = nrot_of(dim)
    ndp = dim + nr
    out = np.zeros(n_dofs(net))
    F = np.zeros((N, dim))
    T = np.zeros((N, nr))
    n = net.normals
    f = net.fn[:, None] * n + net.shear
    np.add.at(F, net.j, f)
    np.add.at(F, net.i, -f)
    ai, aj = net.arms
    if dim == 2:
        c = (n[:, 0] * net.shear[:, 1] - n[:, 1] * net.shear[:, 0])[:, None]
    else:
        c = np.cross(n, net.shear)
    np.add.at(T, net.i, -ai[:, None] * c)
    np.add.at(T, net.j, -aj[:, None] * c)
    a = net.wall_w // 2
    sgn = np.where(net.wall_w % 2 == 0, 1.0, -1.0)  # lo walls push +, hi walls push -
    np.add.at(F, (net.wall_p, a), sgn * net.wall_f)
    out[:N * dim] = F.reshape(-1)
    out[N * dim:N * ndp] = T.reshape(-1)
    Fw = np.bincount(net.wall_w, net.wall_f, minlength=2 * dim)
    V = net.volume
    for b in range(dim):
        out[N * ndp + 2 * b + 1] = Fw[2 * b + 1] - stress * V / net.lengths[b]
    return out


def reequilibrate(packing: Packing, kn: float, ks: float, kw: float, stress: float,
                  friction: float = 1.0, tol: float = 1e-4, stress_tol: float = 1e-3,
                  max_iter: int = 60, strict: bool = True) -> tuple[Packing, dict]:
    """Static equilibrium of ``packing`` at ``(kn, ks, kw)`` under the isotropic ``stress``.

    Returns
    -------
    packing : Packing
        New positions, box, contact history and material (``kn, ks, wall_kn=kw``).
    info : dict
        ``{"iterations", "unbalanced", "stress_error", "converged"}``.

    Raises
    ------
    ConvergenceError
        If ``strict`` and the unbalanced force ratio does not reach ``tol`` (or the wall stress
        ``stress_tol``) within ``max_iter`` steps; with ``strict=False`` the last state is
        returned with ``converged = False``.
    """
    x = packing.positions.copy()
    r = packing.radii
    box = packing.box.copy()
    dim, N = packing.dim, packing.n
    nr = nrot_of(dim)
    ndp = dim + nr
    shear_map = {(int(a), int(b)): packing.contact_shear[k].copy()
                 for k, (a, b) in enumerate(packing.contact_pairs) if b >= 0}
    rmean = float(np.mean(r))
    # first-order start: dilate about the box centre so the mean overlap is the one the same
    # forces need at the new stiffness (fn / kn instead of fn / kn0)
    net0 = _state_network(x, r, box, packing.material.kn, packing.material.kw, shear_map)
    if net0.m:
        dmean = float(np.mean(net0.fn)) * (1.0 / kn - 1.0 / packing.material.kn)
        e = -dmean / float(np.mean(net0.distance))
        c = box.mean(axis=1)
        x = c + (x - c) * (1.0 + e)
        box = c[:, None] + (box - c[:, None]) * (1.0 + e)
    def measure(x, box, smap, keep):
        net = _state_network(x, r, box, kn, kw, smap)
        # rattlers (not kept) neither move nor push: their contacts are left out
        kept = net.subset(keep[net.i] & keep[net.j], keep[net.wall_p])
        res = _residual(kept, stress)
        fmean = float(np.mean(net.fn)) if net.m else 1.0
        Fp = np.linalg.norm(res[:N * dim].reshape(N, dim)[keep], axis=1)
        unbalanced = float(np.mean(Fp)) / fmean if len(Fp) else 0.0  # the DEM's unbalanced ratio
        Fw = np.bincount(kept.wall_w, kept.wall_f, minlength=2 * dim)
        serr = float(np.max(np.abs(Fw / (net.volume / np.repeat(net.lengths, 2)) - stress))) / stress
        return net, res, unbalanced, serr

    keep = np.ones(N, bool)
    net, res, unbalanced, serr = measure(x, box, shear_map, keep)
    for it in range(max_iter + 1):
        held = held_subset(net, kn, ks, kw)
        keep = held.particles
        net, res, unbalanced, serr = measure(x, box, shear_map, keep)
        log.debug("newton %d: unbalanced %.3e stress error %.3e contacts %d removed %d",
                  it, unbalanced, serr, net.m, held.n_removed)
        if unbalanced < tol and serr < stress_tol:
            break
        if it == max_iter:
            if not strict:
                break
            raise ConvergenceError(f"static re-equilibration at Kn = {kn:g} did not converge in "
                                   f"{max_iter} Newton steps (unbalanced force ratio {unbalanced:.2e}, "
                                   f"wall stress error {serr:.2e}); raise max_iter or recompact")
        sub = net.subset(held.contacts, held.walls)
        crow = contact_rows(sub, kn, ks, held.rot_basis, True)
        # the Newton step on the block system of the wall tests (AMG-CG for large packings):
        # particles in their per-particle layout, every hi wall free with the follower coupling
        system = assemble_blocks(net, held.contacts, held.walls, held.particles, held.floating,
                                 held.rot_basis, kn, ks, kw, True)
        V = net.volume
        hi = 2 * np.arange(dim) + 1
        Kfw = np.diag(system.Kww[hi])
        for b in range(dim):
            for c in range(dim):
                if b != c:
                    Kfw[b, c] += stress * V / (net.lengths[b] * net.lengths[c])
        rot = np.einsum("pab,pa->pb", held.rot_basis, res[N * dim:N * ndp].reshape(N, nr))
        rhs_p = np.concatenate([res[:N * dim].reshape(N, dim), rot], axis=1).reshape(-1)
        rhs_p[system.fixed] = 0.0  # torques on the rotation DOFs, in each particle's own basis
        dxp, dyw, _ = solve_bordered(system, rhs_p, hi, Kfw, res[N * ndp + hi], "auto",
                                     near_null=lambda: rigid_modes(net, held.rot_basis))
        dX = dxp.reshape(N, ndp)
        step = np.zeros(len(res))
        step[:N * dim] = dX[:, :dim].reshape(-1)
        step[N * dim:N * ndp] = dX[:, dim:].reshape(-1)
        step[N * ndp + hi] = dyw
        big = np.max(np.abs(step[:N * dim])) / (0.05 * rmean)
        if big > 1.0:  # keep Newton steps small against the contact detection
            step /= big
        s = row_values(crow, step)
        t = tangent_basis(sub.normals)
        dft = -ks * np.einsum("mk,mkd->md", s[:, 1:dim], t)
        merit = unbalanced + serr
        lam = 1.0
        for _ in range(8):  # backtracking: contacts at the opening point make Newton chatter
            smap = dict(shear_map)
            fn_new = sub.fn - lam * kn * s[:, 0]
            for m, (a, b) in enumerate(zip(sub.i.tolist(), sub.j.tolist())):
                fs = sub.shear[m] + lam * dft[m]
                lim = friction * max(fn_new[m], 0.0)
                mag = np.linalg.norm(fs)
                smap[(a, b)] = fs * (lim / mag) if mag > lim > 0 else fs
            xt = x + lam * step[:N * dim].reshape(N, dim)
            bt = box.copy()
            bt[:, 1] += lam * step[N * ndp + 2 * np.arange(dim) + 1]
            nt, rt, ut, st = measure(xt, bt, smap, keep)
            if ut + st < merit:
                break
            lam *= 0.5
        x, box, shear_map, net = xt, bt, smap, nt
    converged = bool(unbalanced < tol and serr < stress_tol)
    info = {"iterations": it, "unbalanced": unbalanced, "stress_error": serr, "converged": converged}
    log.info("re-equilibrated at Kn = %g in %d Newton steps (unbalanced %.1e, stress error %.1e)",
             kn, it, unbalanced, serr)
    pairs = np.stack([net.i, net.j], axis=1) if net.m else np.zeros((0, 2), np.int64)
    mat = packing.material.replace(kn=kn, ks=ks, wall_kn=kw)
    meta = dict(packing.meta, reequilibrated_from_kn=packing.material.kn)
    return packing.replace(positions=x, box=box, material=mat, contact_pairs=pairs,
                           contact_shear=net.shear, meta=meta, stress=stress), info
