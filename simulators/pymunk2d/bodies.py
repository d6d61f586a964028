"""pymunk's part of the engine: the bodies, their time integration and the broad phase.

Two :class:`pymunk.Space` objects hold one :class:`pymunk.Body` per disc each:

* the *motion* space has bodies without shapes. pymunk integrates them
  (``cpSpaceStep``: ``x <- x + v dt``, then ``v <- v + F/m dt``, ``w <- w + T/I dt``; gravity 0,
  space damping 1). Forces and torques are written before each step through
  :func:`pymunk.batch.set_space_bodies`, state is read through :func:`pymunk.batch.get_space_bodies`.
* the *search* space has a :class:`pymunk.Circle` of radius ``r + skin/2`` on each (never moving)
  body. To rebuild the candidate list the bodies are placed at the current positions and the space
  is stepped once: pymunk's bounding-box tree and circle-circle narrow phase create an arbiter
  for every pair closer than the skin. A collision handler sets ``arbiter.process_collision =
  False`` in its ``begin`` callback (the pymunk >= 7 API, ``Space.on_collision``), so pymunk
  never applies a contact impulse; the pairs are read with :func:`pymunk.batch.get_space_arbiters`.

pymunk 7 ``Body.id`` values are opaque handles, not indices, so the native body order and the
id -> index map are read once after the bodies are added (no bodies are added later).
"""

from __future__ import annotations

import numpy as np
import pymunk
import pymunk.batch as pb

_STATE = pb.BodyFields.POSITION | pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
_LOAD = pb.BodyFields.FORCE | pb.BodyFields.TORQUE
_PAIRS = pb.ArbiterFields.BODY_A_ID | pb.ArbiterFields.BODY_B_ID


def _ignore_collision(arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
    """``begin`` callback: pymunk only finds the pair; the engine computes the force."""
    arbiter.process_collision = False


def _native_order(space: pymunk.Space, ids: np.ndarray) -> np.ndarray:
    """Particle index of each body in the space's native iteration order."""
    buf = pb.Buffer()
    pb.get_space_bodies(space, pb.BodyFields.BODY_ID, buf)
    native = np.frombuffer(buf.int_buf(), dtype=np.uintp).astype(np.uint64)
    order = np.argsort(ids)
    return order[np.searchsorted(ids[order], native)]


class PymunkBodies:
    """Discs as pymunk bodies (motion space) plus a pymunk broad phase (search space).

    Parameters
    ----------
    positions, velocities : ndarray, shape (N, 2)
        m, m/s.
    spins : ndarray, shape (N,)
        rad/s.
    radii, masses, inertias : ndarray, shape (N,)
        m, kg, kg m^2 (per unit thickness).
    skin : float
        Verlet skin of the candidate list, m.
    """

    def __init__(self, positions: np.ndarray, velocities: np.ndarray, spins: np.ndarray,
                 radii: np.ndarray, masses: np.ndarray, inertias: np.ndarray, skin: float):
        n = len(radii)
        self.n = n
        self.motion = pymunk.Space()
        self.motion.gravity = (0.0, 0.0)
        self.motion.damping = 1.0
        self.search = pymunk.Space()
        self.search.collision_persistence = 1
        self.search.on_collision(None, None, begin=_ignore_collision)
        mids, sids = np.empty(n, np.uint64), np.empty(n, np.uint64)
        for k in range(n):
            b = pymunk.Body(float(masses[k]), float(inertias[k]))
            b.position = (float(positions[k, 0]), float(positions[k, 1]))
            b.velocity = (float(velocities[k, 0]), float(velocities[k, 1]))
            b.angular_velocity = float(spins[k])
            self.motion.add(b)
            mids[k] = b.id
            s = pymunk.Body(1.0, 1.0)
            s.position = b.position
            self.search.add(s, pymunk.Circle(s, float(radii[k]) + 0.5 * skin))
            sids[k] = s.id
        self._motion_index = _native_order(self.motion, mids)
        self._search_index = _native_order(self.search, sids)
        ident = np.arange(n)
        self._motion_ident = bool(np.array_equal(self._motion_index, ident))
        self._search_ident = bool(np.array_equal(self._search_index, ident))
        self._sorted_sids = np.sort(sids)
        self._sid_index = np.argsort(sids)
        self._state_buf = pb.Buffer()
        self._load = np.zeros((n, 3))
        self._load_buf = pb.Buffer()
        self._load_buf.set_float_buf(self._load)
        self._pos = np.zeros((n, 2))
        self._pos_buf = pb.Buffer()
        self._pos_buf.set_float_buf(self._pos)
        self._pair_buf = pb.Buffer()
        self._search_dt = 1.0

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (N, 2), velocities (N, 2) and spins (N,), in particle order."""
        self._state_buf.clear()
        pb.get_space_bodies(self.motion, _STATE, self._state_buf)
        raw = np.frombuffer(self._state_buf.float_buf()).reshape(self.n, 5)
        if self._motion_ident:
            out = raw.copy()
        else:
            out = np.empty_like(raw)
            out[self._motion_index] = raw
        return out[:, 0:2], out[:, 2:4], out[:, 4]

    def step(self, force: np.ndarray, torque: np.ndarray, dt: float) -> None:
        """Apply ``force`` (N, 2) and ``torque`` (N,) and let pymunk integrate one step ``dt``."""
        if self._motion_ident:
            self._load[:, 0:2] = force
            self._load[:, 2] = torque
        else:
            self._load[:, 0:2] = force[self._motion_index]
            self._load[:, 2] = torque[self._motion_index]
        pb.set_space_bodies(self.motion, _LOAD, self._load_buf)
        self.motion.step(dt)

    def candidates(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pairs closer than the skin at ``positions`` (N, 2), sorted, ``i < j``, int64."""
        self._pos[:] = positions if self._search_ident else positions[self._search_index]
        pb.set_space_bodies(self.search, pb.BodyFields.POSITION, self._pos_buf)
        self.search.step(self._search_dt)  # bodies have zero velocity: only collision detection
        self._pair_buf.clear()
        pb.get_space_arbiters(self.search, _PAIRS, self._pair_buf)
        ids = np.frombuffer(self._pair_buf.int_buf(), dtype=np.uintp).astype(np.uint64).reshape(-1, 2)
        if len(ids) == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        idx = self._sid_index[np.searchsorted(self._sorted_sids, ids)].astype(np.int64)
        i, j = idx.min(axis=1), idx.max(axis=1)
        key = np.unique(i * self.n + j)
        return key // self.n, key % self.n
