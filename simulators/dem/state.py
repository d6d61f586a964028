"""The mutable working state of the numba DEM engine, and its conversions to/from :class:`Packing`.

:class:`DEMState` owns the arrays the kernels of :mod:`._kernels` advance (positions, velocities,
spins, Verlet pairs with their tangential springs, walls). It is private to one run: the public
API passes frozen :class:`~simulators.packing.Packing` objects in and out, so an engine holds
configuration, never history.

Time step: ``dt = dt_safety * min_i sqrt(m_i / k_max)`` with ``k_max = max(Kn, Ks, Kw)``
(unless ``dt`` is given). For two equal particles the leapfrog is stable up to
``sqrt(2) sqrt(m/k)``; a dense packing with rotations needs a few times less.
"""

from __future__ import annotations

import contextlib
import copy
import logging
import math

import numpy as np

from ..contacts import ContactList
from ..errors import BlowUpError
from ..packing import Material, Packing, particle_volumes
from . import _kernels as K
from ._neighbours import build_pairs, csr, merge_history_rows, wall_candidates
from .threads import ThreadGovernor

log = logging.getLogger(__name__)

#: An overlap beyond this fraction of the smaller radius is no granular contact: a blow-up with one
#: is blamed on the packing, not on the time step.
DEEP_OVERLAP = 0.6

#: Below this many particles the default is one thread (a parallel region costs microseconds).
SERIAL_BELOW = 4000

# Verlet-list policy (docs/dem.md, "Neighbours"); any choice here changes the speed only.
#: At a list build the base half skin is set to what all but ``1 / WIDE_PER`` of the particles
#: would move in ``BASE_STEPS`` steps at the speed they moved since the previous build (at
#: least half the ``skin`` option, at most ``SKIN_MAX / 2`` mean radii); a particle that would
#: move more than the base half skin in ``OWN_STEPS`` steps gets a half skin of its own, what it
#: would move in ``OWN_STEPS`` (at most ``WIDE_MAX`` mean radii).
BASE_STEPS = 100
OWN_STEPS = 400
WIDE_PER = 8
SKIN_MAX = 1.0
WIDE_MAX = 0.5
#: A list older than this many steps is rebuilt when its skins are above the floor (the flow
#: that raised them has stopped).
STALE_STEPS = 1000
#: In the affine stage of a compaction, the share of each particle's half skin kept for the
#: affine approach of its neighbours (the rest for its own, non-affine motion).
AFFINE_SHARE = 0.5

@contextlib.contextmanager
def _nthreads(n: int):
    """Run the enclosed kernels on ``n`` numba threads (results do not depend on ``n``)."""
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(n)
    try:
        yield
    finally:
        numba.set_num_threads(before)


class DEMState:
    """Arrays of one running assembly (mutable; private to a run).

    Attributes
    ----------
    x, v : ndarray, shape (N, dim)
        Positions (m) and half-step velocities (m/s): views of :attr:`P`.
    w : ndarray, shape (N, 1) in 2D or (N, 3) in 3D
        Half-step spins, rad/s: a view of :attr:`P`.
    P : ndarray, shape (N, 5) in 2D or (N, 9) in 3D
        The particle records the kernels advance (:func:`._kernels.record_columns`). Write
        ``x``, ``v``, ``w`` in place (``st.v[:] = 0``); rebinding them would detach them.
    box : ndarray, shape (dim, 2)
        Wall positions, m.
    pi, pj : ndarray, shape (M,)
        Verlet pairs (sorted, ``i < j``).
    sh : ndarray, shape (1, M) in 2D or (3, M) in 3D
        Their tangential springs, one row per component (rows keep the vectorised contact loop
        on contiguous memory): in 3D the force on ``j`` (N), in 2D its component ``s`` along the
        tangent ``t = (-n_y, n_x)`` (N); :attr:`shear` gives the (M, dim) force vectors.
    po : ndarray, shape (layout(dim)[2], M)
        Per-pair output of the last force evaluation (:func:`._kernels.layout`): force on ``j``,
        torques on ``i`` and ``j``, normal force.
    """

    def __init__(self, positions, radii, box, material: Material, opts: dict, *, velocities=None,
                 spins=None, history=None):
        self.dim = int(positions.shape[1])
        self.n = int(positions.shape[0])
        self.opts = opts
        import numba

        t = opts["threads"]
        pool = numba.config.NUMBA_NUM_THREADS
        if t is None:
            t = 1 if self.n < SERIAL_BELOW else pool
        # with the default (no fixed count) the count follows the measured step times
        self.governor = ThreadGovernor(max(1, min(int(t), pool)), adaptive=opts["threads"] is None)
        nrot = 1 if self.dim == 2 else 3
        # one record per particle (positions, velocities, spins side by side); x, v, w are views
        self.P = np.zeros((self.n, 2 * self.dim + nrot))
        cx, cv, cw = K.record_columns(self.dim)
        self.x, self.v, self.w = self.P[:, cx], self.P[:, cv], self.P[:, cw]
        self.x[:] = np.asarray(positions, dtype=np.float64)
        if velocities is not None:
            self.v[:] = np.asarray(velocities, dtype=np.float64)
        if spins is not None:
            self.w[:] = np.asarray(spins, dtype=np.float64).reshape(self.n, nrot)
        self.r = np.array(radii, dtype=np.float64)
        self.box = np.array(box, dtype=np.float64).reshape(self.dim, 2)
        scale = float(opts["mass_scale"])
        self.mass = material.density * particle_volumes(self.r, self.dim) * scale
        self.inertia = (0.5 if self.dim == 2 else 0.4) * self.mass * self.r**2
        self.minv = 1.0 / self.mass
        self.iinv = 1.0 / self.inertia
        self.fext = np.zeros((self.n, self.dim))
        self.fnet = np.zeros((self.n, self.dim))
        self.fw = np.zeros((self.n, self.dim))
        self.wall_mode = np.zeros(2 * self.dim, np.int64)
        self.wall_target = np.zeros(2 * self.dim)
        self.wall_vel = np.zeros(2 * self.dim)
        self.wforce = np.zeros(2 * self.dim)
        self.wcount = np.zeros(2 * self.dim, np.int64)
        self.area = np.zeros(2 * self.dim)
        self.box_at_force = self.box.copy()
        self.flags = np.zeros(2, np.int64)
        self.steps = 0
        self._affine = False
        self.rebuilds = 0
        self.wall_refreshes = 0
        self.built_at = 0
        rm = float(self.r.mean())
        #: mean radius, m (the radii never change in a run)
        self.r_mean = rm
        #: the skin option (m): the floor of the base skin
        self.skin0 = float(opts["skin"]) * rm
        #: the base skin now (m; raised while everything moves, as in a compaction)
        self.skin = self.skin0
        self.skin_max = max(SKIN_MAX * rm, self.skin0)
        self.wide_max = max(WIDE_MAX * rm, 0.5 * self.skin_max)
        #: each particle's half skin (m): the base half skin, more for rattlers
        self.h = np.full(self.n, 0.5 * self.skin)
        self.pi = np.zeros(0, np.int64)
        self.pj = np.zeros(0, np.int64)
        self.sh = np.zeros((K.layout(self.dim)[1], 0))
        self.set_material(material)
        self.rebuild()
        if history is not None:
            hi, hj, hs = history
            if self.dim == 2:
                # the stored force turned onto the current tangent, magnitude kept (as each step does)
                along = np.sum(hs * self._tangents(hi, hj), axis=1)
                hs = (np.copysign(np.hypot(hs[:, 0], hs[:, 1]), along))[:, None]
            self.sh = merge_history_rows(hi, hj, hs.T, self.pi, self.pj)
        self.refresh_forces()

    @property
    def affine(self) -> bool:
        """Carry the particles with the walls (the affine stage of a compaction). Setting it
        rebuilds the Verlet list, whose displacement limits depend on it (:meth:`_rebuild`)."""
        return self._affine

    @affine.setter
    def affine(self, on: bool) -> None:
        if bool(on) != self._affine:
            self._affine = bool(on)
            self.rebuild()

    def copy(self) -> "DEMState":
        """An independent copy of the whole state (every array copied, ``x, v, w`` views of the new
        ``P``): running the copy gives bitwise the trajectory the original would have run."""
        new = copy.copy(self)
        for k, val in vars(self).items():
            if isinstance(val, np.ndarray):
                setattr(new, k, val.copy())
        cx, cv, cw = K.record_columns(self.dim)
        new.x, new.v, new.w = new.P[:, cx], new.P[:, cv], new.P[:, cw]
        new.governor = copy.deepcopy(self.governor)
        return new

    # ------------------------------------------------------------------ set-up
    @classmethod
    def from_packing(cls, packing: Packing, material: Material, opts: dict) -> "DEMState":
        """State of ``packing`` with contact model ``material`` (its shear history kept)."""
        pairs, shear = packing.contact_pairs, packing.contact_shear
        keep = pairs[:, 1] >= 0 if len(pairs) else np.zeros(0, bool)
        hist = None
        if np.any(keep):
            p, s = pairs[keep], shear[keep]
            order = np.lexsort((p[:, 1], p[:, 0]))
            hist = (np.ascontiguousarray(p[order, 0]), np.ascontiguousarray(p[order, 1]),
                    np.ascontiguousarray(s[order]))
        return cls(packing.positions, packing.radii, packing.box, material, opts,
                   velocities=packing.velocities, spins=packing.spins, history=hist)

    def set_material(self, material: Material) -> None:
        """Set stiffnesses, friction and damping; recompute the time step.

        Existing shear springs keep their force (the new Ks applies to increments) and are
        capped at the new Coulomb limit at the next step.
        """
        self.material = material
        self.kn, self.ks, self.mu = float(material.kn), float(material.ks), float(material.friction)
        self.kw, self.damping = float(material.kw), float(material.damping)
        if self.opts["dt"] is not None:
            self.dt = float(self.opts["dt"])
        else:
            kmax = max(self.kn, self.ks, self.kw)
            self.dt = float(self.opts["dt_safety"]) * math.sqrt(float(self.mass.min()) / kmax)
        self.vlim = (0.1 * self.r / self.dt) ** 2
        self.t_contact = math.sqrt(float(np.median(self.mass)) / self.kn)

    def rebuild(self) -> None:
        """Rebuild the Verlet list, keeping the shear history of the pairs still listed."""
        with _nthreads(self.threads):
            self._rebuild()

    def _rebuild(self) -> None:
        # a contiguous copy of the positions: the builders are compiled for C-ordered arrays
        x = np.ascontiguousarray(self.x)
        ni, nj = build_pairs(x, self.r, self.skin, self.opts["neighbour"], self.h,
                             parallel=self.governor.most > 1)
        self.sh = merge_history_rows(self.pi, self.pj, self.sh, ni, nj)
        self.pi, self.pj = ni, nj
        m = len(ni)
        ng, _, npo = K.layout(self.dim)
        self.g = np.zeros((ng, m))
        K.fill_radii(self.g, self.r, ni, nj)
        self.po = np.zeros((npo, m))
        self.istart, self.jstart, self.jidx = csr(self.n, ni, nj)
        self.box_built = self.box.copy()
        if getattr(self, "_affine", False):
            # Affine stage (docs/dem.md, "Neighbours"): x_ref moves with the walls, so a particle's
            # check sees only its own motion u_p. A pair at distance d0 >= r_i + r_j + h_i + h_j at
            # the build is at d >= f d0 - |u_i| - |u_j| after the walls shrank every side to at
            # least f of its length; with |u_p| <= f_stop h_p - (1 - f_stop) r_p and f >= f_stop that
            # is >= r_i + r_j: it cannot touch before the list is due.
            e = AFFINE_SHARE * float(np.min(self.h / (self.r + self.h)))
            self.f_stop = 1.0 - e
            lim = self.h - e * (self.h + self.r)
        else:
            self.f_stop = 0.0
            lim = self.h
        self.lim2 = lim * lim
        self.wskin = 0.5 * self.skin
        self.wcand = wall_candidates(self.x, self.r, self.box, self.h + self.wskin)
        self.fw[:] = 0.0
        self.x_ref = x.copy()
        self.box_ref = self.box.copy()
        self.rebuilds += 1
        self.built_at = self.steps
        self.widest = max(getattr(self, "widest", 0.0), float(self.h.max()))

    def _refresh_walls(self) -> None:
        """New wall candidates at the current wall positions, the Verlet list kept.

        A particle ``p`` not chosen is at least ``r_p + h_p + W + d_p`` from every wall, with
        ``d_p`` its displacement since the list build and ``W`` the wall skin; until the next
        refresh it moves at most ``d_p + h_p`` from here and a wall at most ``W``, so it
        cannot touch one.
        """
        d = np.sqrt(np.sum((self.x - self.x_ref) ** 2, axis=1))
        self.wcand = wall_candidates(self.x, self.r, self.box, self.h + self.wskin + d)
        self.fw[:] = 0.0
        self.box_ref = self.box.copy()
        self.wall_refreshes += 1

    def _list_due(self) -> None:
        """Choose the skins of the next list from how the particles moved since the last one, and
        build it (some particle has moved its half skin, or the list is stale).

        With ``u_p`` the distance particle ``p`` moved since the last build over the steps taken,
        the base half skin is the ``1 - 1/WIDE_PER`` quantile of ``u BASE_STEPS`` (clipped to
        ``[skin / 2, SKIN_MAX / 2]`` with ``skin`` the option) and each particle's half skin is
        ``u_p OWN_STEPS`` (clipped to ``[base, WIDE_MAX]``, and at least half its last one:
        rattlers rest between kicks). In a jammed packing nearly every particle keeps the
        floor and the few that move (rattlers, a region rearranging) get room of their own, so
        they no longer force everyone's list to be rebuilt every few dozen steps; when the
        whole assembly flows (a compaction) the base grows with the flow. The list only ever
        holds more pairs than touch, so none of this changes a result.
        """
        d = np.sqrt(np.sum((self.x - self.x_ref) ** 2, axis=1))
        u = d / max(self.steps - self.built_at, 1)
        base = float(np.quantile(u, 1.0 - 1.0 / WIDE_PER)) * BASE_STEPS
        if self._affine:
            # room for the affine approach of BASE_STEPS more steps at the strain rate since the
            # last build: AFFINE_SHARE h / (r + h) >= that strain (see _rebuild)
            shrink = 1.0 - float(np.min((self.box[:, 1] - self.box[:, 0])
                                        / (self.box_built[:, 1] - self.box_built[:, 0])))
            e = max(shrink, 0.0) / max(self.steps - self.built_at, 1) * BASE_STEPS
            if e < 0.5 * AFFINE_SHARE:
                base = max(base, e * float(self.r.max()) / (AFFINE_SHARE - e))
            else:
                base = 0.5 * self.skin_max
        base = min(max(base, 0.5 * self.skin0), 0.5 * self.skin_max)
        self.skin = 2.0 * base
        own = np.where(u * OWN_STEPS > base, u * OWN_STEPS, 0.0)
        self.h = np.clip(np.maximum(own, 0.5 * self.h), base, self.wide_max)
        self._rebuild()

    @property
    def shear(self) -> np.ndarray:
        """Tangential spring force on ``j`` of every pair, N, shape (M, dim).

        3D: a view of :attr:`sh`; 2D: ``s t`` with the tangent ``t`` of the last evaluation (as
        :attr:`fpair`, from which it is recovered).
        """
        if self.dim == 3:
            return self.sh.T
        # the tangent of the last evaluation, recovered from its output: (f0, f1) = fn n + s t
        s, fn = self.sh[0], self.fnp
        f0, f1 = self.po[0], self.po[1]
        q = fn * fn + s * s
        q = np.where(q > 0, q, np.inf)
        return np.stack([-(fn * f1 - s * f0) / q * s, (fn * f0 + s * f1) / q * s], axis=1)

    def _tangents(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """2D unit tangents ``t = (-n_y, n_x)`` of pairs ``(i, j)`` at the current positions,
        shape (len(i), 2); a pair at zero distance gets ``t = 0``."""
        d = self.x[j] - self.x[i]
        dist = np.hypot(d[:, 0], d[:, 1])
        n = d / np.where(dist > 0, dist, np.inf)[:, None]
        return np.stack([-n[:, 1], n[:, 0]], axis=1)

    @property
    def fpair(self) -> np.ndarray:
        """Contact force on ``j`` of every pair at the last evaluation, N, shape (M, dim) (a view)."""
        return self.po[:self.dim].T

    @property
    def fnp(self) -> np.ndarray:
        """Normal force magnitude of every pair at the last evaluation, N, shape (M,) (a view)."""
        return self.po[K.fn_row(self.dim)]

    @property
    def threads(self) -> int:
        """Threads the kernels use now (:class:`.threads.ThreadGovernor`)."""
        return self.governor.current

    # ------------------------------------------------------------------ running
    def run(self, nsteps: int) -> None:
        """Advance ``nsteps`` time steps with the current wall modes; rebuild lists as needed.

        Raises
        ------
        BlowUpError
            NaN, a particle moving more than a tenth of its radius in one step, or a particle
            outside the box.
        """
        with self.governor.timed() as chunk, _nthreads(chunk.threads):
            self._run(int(nsteps))
            chunk.steps = int(nsteps)
        self._check_box()

    def _run(self, left: int) -> None:
        import numba

        while left > 0:
            done = K.RUN[self.dim](left, self.dim, self.dt, self.P, self.r, self.minv, self.iinv,
                          self.fext, self.pi, self.pj, self.g, self.sh, self.po, self.istart, self.jstart, self.jidx, self.wcand, self.fw, self.box, self.box_ref,
                          self.x_ref, self.wall_mode, self.wall_target, self.wall_vel, self.kn, self.ks,
                          self.mu, self.kw, self.damping, float(self.opts["servo_gain"]), self.vmax_base,
                          self.wskin, self.lim2, self.vlim, self.fnet, self.wforce, self.wcount, self.area,
                          self.box_at_force, self.flags, self.box_built, self.f_stop,
                          0.25 / self.r_mean,
                          numba.get_num_threads(), self._affine)
            left -= done
            self.steps += done
            if self.flags[1]:
                self._blowup("a particle moved more than a tenth of its radius in one step "
                             "(or its velocity is NaN)")
            if self.flags[0] == K.ST_WALLS:
                self._refresh_walls()
            elif self.flags[0] == K.ST_REBUILD:
                self._list_due()
        if self.steps - self.built_at > STALE_STEPS and np.any(self.h > 0.5 * self.skin0):
            # the flow that raised the skins is over: a list of fewer pairs is faster
            self._list_due()

    @property
    def vmax_base(self) -> float:
        """Largest servo wall speed outside the affine stage, m/s (``servo_vmax`` mean radii a
        contact time)."""
        return float(self.opts["servo_vmax"]) * self.r_mean / self.t_contact

    @property
    def vmax(self) -> float:
        """Largest servo wall speed now, m/s (in the affine stage: the speed at which neighbours
        approach each other, so the walls go faster by the box side over a diameter / 2; the
        step loop evaluates this every step, from :attr:`vmax_base`)."""
        v = self.vmax_base
        if self._affine:
            v *= max(float(np.max(self.box[:, 1] - self.box[:, 0])) / (4.0 * self.r_mean), 1.0)
        return v

    def _check_box(self) -> None:
        if not np.all(np.isfinite(self.x)) or not np.all(np.isfinite(self.box)):
            self._blowup("positions or walls became NaN")
        for a in range(self.dim):
            if np.any(self.x[:, a] < self.box[a, 0] - self.r) or np.any(self.x[:, a] > self.box[a, 1] + self.r):
                self._blowup(f"a particle left the box through a wall normal to axis {a}")
        if np.any(self.box[:, 1] - self.box[:, 0] <= 0):
            self._blowup("two opposite walls crossed")

    def deepest_overlap(self) -> tuple[float, int, int]:
        """The largest particle-particle overlap over the smaller radius, and its pair (Verlet pairs)."""
        if self.pi.size == 0:
            return 0.0, -1, -1
        d = np.linalg.norm(self.x[self.pj] - self.x[self.pi], axis=1)
        rel = (self.r[self.pi] + self.r[self.pj] - d) / np.minimum(self.r[self.pi], self.r[self.pj])
        k = int(np.argmax(rel))
        return float(rel[k]), int(self.pi[k]), int(self.pj[k])

    def _blowup(self, what: str) -> None:
        rel, i, j = self.deepest_overlap()
        if rel > DEEP_OVERLAP:  # the start, not the time step, is the cause
            raise BlowUpError(
                f"the integration diverged after {self.steps} steps: {what}; particles {i} and {j} "
                f"overlap by {rel:.0%} of the smaller radius, so their contact force is far from any "
                "equilibrium: the packing (or its radii) cannot be what the stresses of a granular "
                "specimen produce; check the file's radius column (radius, not diameter) and units")
        raise BlowUpError(
            f"the integration diverged after {self.steps} steps: {what}; dt = {self.dt:.3g} s "
            f"(dt_safety = {self.opts['dt_safety']}); use a smaller timestep (option dt_safety, "
            f"e.g. {float(self.opts['dt_safety']) / 4:g}) or a larger mass_scale")

    def refresh_forces(self) -> None:
        """Evaluate contact and wall forces at the current positions without moving anything."""
        with _nthreads(self.threads):
            K._pair_forces(self.dim, 0.0, self.P, self.pi, self.pj, self.g,
                           self.sh, self.po, self.kn, self.ks, self.mu)
        K._wall_forces(self.dim, self.P, self.r, self.box, self.wcand, self.fw, self.kw, self.wforce,
                       self.wcount)
        self.box_at_force[:] = self.box
        net = self.fw + self.fext
        np.add.at(net, self.pj, self.fpair)
        np.add.at(net, self.pi, -self.fpair)
        self.fnet[:] = net

    # ------------------------------------------------------------------ measures
    def face_areas(self, box: np.ndarray | None = None) -> np.ndarray:
        """Area of each wall face (2D: length x unit thickness), shape (2*dim,)."""
        b = self.box if box is None else box
        L = b[:, 1] - b[:, 0]
        return np.array([np.prod(np.delete(L, q // 2)) for q in range(2 * self.dim)])

    def wall_stress(self) -> np.ndarray:
        """Normal stress on each wall at the last force evaluation, Pa, shape (2*dim,)."""
        return self.wforce / self.face_areas(self.box_at_force)

    def balance(self) -> tuple[float, float]:
        """(unbalanced-force ratio, kinetic energy J) at the last step."""
        fnet, fc, ke = K._balance(self.dim, self.fnet, self.po, self.P, self.mass, self.inertia)
        return (fnet / fc if fc > 0 else (0.0 if fnet == 0 else math.inf)), ke

    def elastic_energy(self) -> float:
        """Energy stored in the normal, shear and wall springs, J."""
        e = 0.5 * float(np.sum(self.fnp**2)) / self.kn
        if self.ks > 0:
            e += 0.5 * float(np.sum(self.shear**2)) / self.ks
        ow = self.r[:, None] - np.concatenate(
            [np.stack([self.x[:, a] - self.box[a, 0], self.box[a, 1] - self.x[:, a]], axis=1)
             for a in range(self.dim)], axis=1)
        return e + 0.5 * self.kw * float(np.sum(np.clip(ow, 0, None) ** 2))

    def contact_list(self) -> ContactList:
        """Force-carrying particle-particle contacts at the last force evaluation."""
        on = self.fnp > 0
        i, j = self.pi[on], self.pj[on]
        return ContactList(i=i.copy(), j=j.copy(), branch=self.x[j] - self.x[i],
                           normal_force=self.fnp[on].copy(), shear_force=self.shear[on].copy())

    def to_packing(self, stress: float, meta: dict, material: Material | None = None) -> Packing:
        """Frozen snapshot with the whole state (contact history includes wall contacts)."""
        on = self.fnp > 0
        pairs = [np.stack([self.pi[on], self.pj[on]], axis=1)]
        shear = [self.shear[on]]
        for a in range(self.dim):
            for s in range(2):
                gap = (self.x[:, a] - self.box[a, 0]) if s == 0 else (self.box[a, 1] - self.x[:, a])
                idx = np.flatnonzero(self.r - gap > 0)
                pairs.append(np.stack([idx, np.full(len(idx), -1 - (2 * a + s))], axis=1))
                shear.append(np.zeros((len(idx), self.dim)))
        scale = float(self.opts["mass_scale"])
        if scale != 1.0:
            meta = dict(meta, mass_scale=scale)
        return Packing(positions=self.x.copy(), radii=self.r.copy(), box=self.box.copy(),
                       material=material or self.material, stress=stress, velocities=self.v.copy(),
                       spins=self.w.copy(), contact_pairs=np.concatenate(pairs).astype(np.int64),
                       contact_shear=np.concatenate(shear), meta=meta)

