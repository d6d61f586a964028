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
``a = r - overlap/2``. The stored shear forces are a :class:`ShearHistory` (sorted pair keys,
looked up with ``np.searchsorted``).

The iteration:

* a first-order start (the box dilated so the mean overlap fits the new ``Kn``);
* inexact Newton steps: the linear solve to :data:`NEWTON_RTOL` (Jacobi-CG for large systems,
  its products on numba's threads from a float32 copy of the matrix: at that tolerance the
  copy's rounding, about 1e-7, is immaterial, and the products are memory-bound);
* each particle's step relative to the affine stretch of the walls' step shortened to
  :data:`STEP_CAP` mean radii (nearly free particles in soft modes of the linearisation
  would otherwise leave the contact detection behind);
* a backtracking line search on the unbalanced ratio plus the stress error;
* stop at the DEM's tolerances, or when the iteration stalls (:data:`STALL_STEPS`), returning
  the best state.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ..contacts import box_overlaps, overlapping_pairs
from ..errors import ConvergenceError, RunError
from ..packing import Packing
from .assembly import n_dofs, nrot_of
from .blocks import assemble_blocks, contact_strain_rates
from .network import ContactNetwork
from .solve import auto_method, solve_bordered
from .stability import held_subset

log = logging.getLogger(__name__)

#: Largest translation of one particle in one Newton step, in mean radii: a particle whose
#: step is longer (a nearly free particle in a soft mode of the linearisation) has its whole
#: step (translations and rotations) shortened to it; the others keep theirs.
STEP_CAP = 0.05

#: Relative residual of the linear solve of a Newton step (inexact Newton). The step's own
#: error is then this fraction of the residual it corrects; the stopping test is on the
#: nonlinear residual, so it does not depend on it. Large systems (where the tests use AMG-CG)
#: solve their steps by Jacobi-CG: at this tolerance it needs no hierarchy, whose setup cost
#: more than the whole step (measured on compacted 1e4- and 1e5-sphere packings, docs/linear.md).
NEWTON_RTOL = 1e-3

#: The iteration stops (not converged) when ``STALL_STEPS`` steps in a row have not brought the
#: merit (unbalanced ratio + stress error) below ``STALL_GAIN`` times its best value while the
#: best ratio is below ``STALL_BELOW``, and returns the best state: a few nearly free particles
#: in soft modes, or contacts at the opening point, then make Newton cycle or creep, and the
#: remaining steps would not change the state. Further from equilibrium a plateau can end (a
#: packing finding its new contacts), so the iteration goes on to ``max_iter``.
STALL_STEPS = 5
STALL_GAIN = 0.9
STALL_BELOW = 1e-2


@dataclass(frozen=True)
class ShearHistory:
    """Stored shear forces of contact pairs, looked up by pair key ``i * n + j``.

    Attributes
    ----------
    n : int
        Number of particles (the key base).
    keys : ndarray of int64, shape (K,)
        Sorted, unique pair keys.
    values : ndarray, shape (K, dim)
        Shear force of each pair (on ``j``, global frame), N.
    """

    n: int
    keys: np.ndarray
    values: np.ndarray

    @classmethod
    def from_pairs(cls, n: int, i: np.ndarray, j: np.ndarray, values: np.ndarray) -> "ShearHistory":
        """The history of pairs ``(i, j)`` (ndarray of int, shape (K,)); a repeated pair keeps
        its last value."""
        return cls(n, np.zeros(0, np.int64), np.zeros((0, values.shape[1]))).updated(i, j, values)

    def lookup(self, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(found, index)`` of pairs ``(i, j)``: ``found`` ndarray of bool, shape (M,), and
        the row of ``values`` of each found pair (meaningless where not found)."""
        key = np.asarray(i, np.int64) * self.n + np.asarray(j, np.int64)
        pos = np.searchsorted(self.keys, key)
        pos = np.minimum(pos, max(len(self.keys) - 1, 0))
        found = (self.keys[pos] == key) if len(self.keys) else np.zeros(len(key), bool)
        return found, pos

    def updated(self, i: np.ndarray, j: np.ndarray, values: np.ndarray) -> "ShearHistory":
        """A new history with pairs ``(i, j)`` set to ``values`` (shape (M, dim)); the other
        pairs keep theirs (a repeated pair keeps its last value)."""
        key = np.concatenate([self.keys, np.asarray(i, np.int64) * self.n + np.asarray(j, np.int64)])
        val = np.concatenate([self.values, np.asarray(values, float).reshape(len(key) - len(self.keys),
                                                                             self.values.shape[1])])
        order = np.argsort(key, kind="stable")
        key, val = key[order], val[order]
        last = np.ones(len(key), bool)
        last[:-1] = key[1:] != key[:-1]
        return ShearHistory(self.n, key[last], val[last])


def _state_network(x, r, box, kn, kw, hist: ShearHistory) -> ContactNetwork:
    """The contacts of positions ``x`` in ``box``, with the stored shear forces of ``hist``
    turned into each contact's current tangent plane (their magnitude kept)."""
    i, j = overlapping_pairs(x, r)
    d = x[j] - x[i]
    dist = np.linalg.norm(d, axis=1)
    n = d / dist[:, None]
    fn = kn * (r[i] + r[j] - dist)
    sh = np.zeros_like(d)
    found, pos = hist.lookup(i, j)
    if found.any():
        s = hist.values[pos[found]]
        nf = n[found]
        t = s - np.einsum("md,md->m", s, nf)[:, None] * nf  # into the current tangent plane
        old, new = np.linalg.norm(s, axis=1), np.linalg.norm(t, axis=1)
        pos_new = new > 0
        t[pos_new] *= (old[pos_new] / new[pos_new])[:, None]
        sh[found] = t
    wov = box_overlaps(x, r, box)
    p, w = np.nonzero(wov > 0)
    return ContactNetwork(x, r, i, j, d, fn, sh, p.astype(np.int64), w.astype(np.int64),
                          kw * wov[p, w], box[:, 1] - box[:, 0], False)


def capped_shear(fs: np.ndarray, fn: np.ndarray, friction: float) -> np.ndarray:
    """Shear forces ``fs`` (shape (M, dim), N) capped at ``friction * max(fn, 0)`` (Coulomb);
    a contact whose cap is 0 (opening) keeps its force."""
    lim = friction * np.maximum(fn, 0.0)
    mag = np.linalg.norm(fs, axis=1)
    over = (mag > lim) & (lim > 0)
    out = fs.copy()
    out[over] *= (lim[over] / mag[over])[:, None]
    return out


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

    Parameters
    ----------
    packing : Packing
    kn, ks, kw : float
        Contact and wall stiffnesses, N/m.
    stress : float
        Confining stress every wall holds over its current face, Pa.
    friction : float
        Coulomb coefficient capping the stored shear forces.
    tol, stress_tol : float
        Unbalanced-force ratio and relative wall-stress error to stop at.
    max_iter : int
        Newton steps at most.
    strict : bool
        Raise if not converged (else return the last state, or the best one when the iteration
        stalls, with ``converged = False``).

    Returns
    -------
    packing : Packing
        New positions, box, contact history and material (``kn, ks, wall_kn=kw``).
    info : dict
        ``{"iterations", "unbalanced", "stress_error", "converged", "stalled",
        "cg_iterations"}``.

    Raises
    ------
    ConvergenceError
        If ``strict`` and the unbalanced force ratio does not reach ``tol`` (or the wall stress
        ``stress_tol``) within ``max_iter`` steps.
    """
    x = packing.positions.copy()
    r = packing.radii
    box = packing.box.copy()
    dim, N = packing.dim, packing.n
    nr = nrot_of(dim)
    ndp = dim + nr
    cp = np.asarray(packing.contact_pairs, np.int64).reshape(-1, 2)
    real = cp[:, 1] >= 0
    hist = ShearHistory.from_pairs(N, cp[real, 0], cp[real, 1],
                                   np.asarray(packing.contact_shear, float).reshape(len(cp), dim)[real])
    rmean = float(np.mean(r))
    # first-order start: dilate about the box centre so the mean overlap is the one the same
    # forces need at the new stiffness (fn / kn instead of fn / kn0)
    net0 = _state_network(x, r, box, packing.material.kn, packing.material.kw, hist)
    if net0.m:
        dmean = float(np.mean(net0.fn)) * (1.0 / kn - 1.0 / packing.material.kn)
        e = -dmean / float(np.mean(net0.distance))
        if not (math.isfinite(e) and e > -0.9):
            # the overlaps the same forces need at this Kn are nearly the centre distances: the start
            # would shrink the packing to a tenth of its size or less (or invert it)
            raise RunError(f"at Kn = {kn:g} N/m the packing's contact forces need a mean overlap of {dmean:.3g} m, "
                           f"over 90% of the mean branch length {float(np.mean(net0.distance)):.3g} m: contacts this "
                           "soft hold no packing at this stress (raise Kn or lower the stress)")
        c = box.mean(axis=1)
        x = c + (x - c) * (1.0 + e)
        box = c[:, None] + (box - c[:, None]) * (1.0 + e)
    del net0

    def balance(net, keep):
        # rattlers (not kept) neither move nor push: their contacts are left out
        kept = net.subset(keep[net.i] & keep[net.j], keep[net.wall_p])
        res = _residual(kept, stress)
        fmean = float(np.mean(net.fn)) if net.m else 1.0
        Fp = np.linalg.norm(res[:N * dim].reshape(N, dim)[keep], axis=1)
        unbalanced = float(np.mean(Fp)) / fmean if len(Fp) else 0.0  # the DEM's unbalanced ratio
        Fw = np.bincount(kept.wall_w, kept.wall_f, minlength=2 * dim)
        serr = float(np.max(np.abs(Fw / (net.volume / np.repeat(net.lengths, 2)) - stress))) / stress
        return res, unbalanced, serr

    net = _state_network(x, r, box, kn, kw, hist)
    cg_total = 0
    best, stalled = None, False
    hi = 2 * np.arange(dim) + 1
    for it in range(max_iter + 1):
        held = held_subset(net, kn, ks, kw)
        keep = held.particles
        res, unbalanced, serr = balance(net, keep)
        log.debug("newton %d: unbalanced %.3e stress error %.3e contacts %d removed %d",
                  it, unbalanced, serr, net.m, held.n_removed)
        if unbalanced < tol and serr < stress_tol:
            break
        if best is None or unbalanced + serr < STALL_GAIN * best[0]:
            best = (unbalanced + serr, it, x, box, hist, net, unbalanced, serr)
        elif it - best[1] >= STALL_STEPS and best[6] < STALL_BELOW:
            _, _, x, box, hist, net, unbalanced, serr = best
            stalled = True
            log.debug("newton %d: no gain in %d steps; back to step %d", it, STALL_STEPS, best[1])
            break
        if it == max_iter:
            if not strict:
                break
            raise ConvergenceError(f"static re-equilibration at Kn = {kn:g} did not converge in "
                                   f"{max_iter} Newton steps (unbalanced force ratio {unbalanced:.2e}, "
                                   f"wall stress error {serr:.2e}); raise max_iter or recompact")
        sub = net.subset(held.contacts, held.walls)
        # the Newton step on the block system of the wall tests: particles in their
        # per-particle layout, every hi wall free with the follower coupling
        system = assemble_blocks(net, held.contacts, held.walls, held.particles, held.floating,
                                 held.rot_basis, kn, ks, kw, True)
        V = net.volume
        Kfw = np.diag(system.Kww[hi])
        for b in range(dim):
            for c in range(dim):
                if b != c:
                    Kfw[b, c] += stress * V / (net.lengths[b] * net.lengths[c])
        rot = np.einsum("pab,pa->pb", held.rot_basis, res[N * dim:N * ndp].reshape(N, nr))
        rhs_p = np.concatenate([res[:N * dim].reshape(N, dim), rot], axis=1).reshape(-1)
        rhs_p[system.fixed] = 0.0  # torques on the rotation DOFs, in each particle's own basis
        method = auto_method(system.Kpp.shape[0] + dim, dim)
        # the two-level correction of the iterative solve on the modes that move each hi wall
        # with the affine stretch of the particles (as in the tests: 24% fewer CG iterations
        # on the compacted 1e4-sphere packing)
        Zw = np.zeros((N * ndp + dim, dim))
        for b in range(dim):
            zp = np.zeros((N, ndp))
            zp[:, b] = (x[:, b] - box[b, 0]) / (box[b, 1] - box[b, 0])
            zp = zp.reshape(-1)
            zp[system.fixed] = 0.0
            Zw[:N * ndp, b] = zp
            Zw[N * ndp + b, b] = 1.0
        dxp, dyw, sinfo = solve_bordered(system, rhs_p, hi, Kfw, res[N * ndp + hi],
                                         "cg" if method == "amg" else method, rtol=NEWTON_RTOL,
                                         wall_modes=Zw, single_matrix=method == "amg")
        cg_total += sinfo["iterations"]
        del system
        full = dxp.reshape(N, ndp)
        # keep each particle's step small against the contact detection. First try: each
        # particle's move relative to the affine stretch that follows the walls (lo walls fixed,
        # hi walls by dyw) cut to STEP_CAP, the others' steps kept; if that does not lower the
        # merit, the whole step scaled down by its longest move, and backtracking on that
        aff = (x - box[:, 0]) * (dyw / (box[:, 1] - box[:, 0]))
        move = np.linalg.norm(full[:, :dim] - aff, axis=1) / (STEP_CAP * rmean)
        clip = move > 1.0
        dX = full.copy()
        f = 1.0 / move[clip]
        dX[clip, :dim] = aff[clip] + f[:, None] * (full[clip, :dim] - aff[clip])
        dX[clip, dim:] *= f[:, None]
        big = max(float(np.max(np.abs(full[:, :dim]))) / (STEP_CAP * rmean) if N else 0.0, 1.0)
        candidates = [(dX, dyw, 1.0)] if clip.any() or big > 1.0 else []
        candidates += [(full / big, dyw / big, 0.5 ** k) for k in range(8)]
        merit = unbalanced + serr
        rates = {}
        for tried, (dx, dw, lam) in enumerate(candidates):  # backtracking: contacts at the
            if id(dx) not in rates:                          # opening point make Newton chatter
                rates[id(dx)] = contact_strain_rates(sub, np.ones(sub.m, bool), held.rot_basis, dx, kn, ks)
            dfn, dft = rates[id(dx)]
            h_try = hist.updated(sub.i, sub.j,
                                 capped_shear(sub.shear + lam * dft, sub.fn + lam * dfn, friction))
            xt = x + lam * dx[:, :dim]
            bt = box.copy()
            bt[:, 1] += lam * dw
            nt = _state_network(xt, r, bt, kn, kw, h_try)
            _, ut, st = balance(nt, keep)
            if ut + st < merit:
                break
        log.debug("  step: %d particles past the cap (longest %.3g caps), %s", int(np.count_nonzero(clip)),
                  float(move.max()) if N else 0.0,
                  "clipped step" if candidates[0][0] is dX and tried == 0 else f"step / {big:.3g} x {lam:.3g}")
        x, box, hist, net = xt, bt, h_try, nt
    converged = bool(unbalanced < tol and serr < stress_tol)
    info = {"iterations": it, "unbalanced": unbalanced, "stress_error": serr, "converged": converged,
            "stalled": stalled, "cg_iterations": cg_total}
    log.info("re-equilibrated at Kn = %g in %d Newton steps (unbalanced %.1e, stress error %.1e, "
             "%d CG iterations%s)", kn, it, unbalanced, serr, cg_total, ", stalled" if stalled else "")
    if np.any(box[:, 1] <= box[:, 0]):  # the walls passed each other: no equilibrium near this packing
        why = (f"static re-equilibration at Kn = {kn:g}: the walls crossed after {it} Newton steps (the packing "
               "collapses at this stiffness); recompact at it instead")
        if strict:
            raise ConvergenceError(why)
        log.info("%s", why)
        return packing, {**info, "converged": False, "unbalanced": float("inf"), "walls_crossed": True}
    pairs = np.stack([net.i, net.j], axis=1) if net.m else np.zeros((0, 2), np.int64)
    mat = packing.material.replace(kn=kn, ks=ks, wall_kn=kw)
    meta = dict(packing.meta, reequilibrated_from_kn=packing.material.kn)
    return packing.replace(positions=x, box=box, material=mat, contact_pairs=pairs,
                           contact_shear=net.shear, meta=meta, stress=stress), info
