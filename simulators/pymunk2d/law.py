"""The linear contact law, wall contacts and local damping of the pymunk engine (pure numpy).

Contact law (linear, as in PFC's linear model; Section 3.1 of Qu et al. 2019 uses it)
--------------------------------------------------------------------------------------
For a candidate pair ``(i, j)`` with branch ``d = x_j - x_i``, distance ``|d|``, unit normal
``n = d / |d|`` and overlap ``delta = r_i + r_j - |d|``:

* normal force on ``j``: ``F_n n`` with ``F_n = Kn * delta`` if ``delta > 0`` (compression only);
* tangential direction ``t = (-n_y, n_x)``; the tangential spring force on ``j`` is stored as the
  *scalar* ``f_s`` along ``t``. Because ``t`` is built from the current normal, the stored force
  turns exactly with the contact plane (the 2D form of "rotated with the contact plane");
* incremental update ``f_s <- f_s - Ks * (v_c . t) dt`` with the relative tangential velocity of
  the contact point of ``j`` with respect to that of ``i``,
  ``v_c . t = (v_j - v_i) . t - a_j w_j - a_i w_i``, contact arms ``a = r - delta/2`` (the contact
  point sits in the middle of the overlap);
* Coulomb cap ``|f_s| <= mu F_n``; a pair that stops overlapping loses its history;
* torques ``-a_i f_s`` on ``i`` and ``-a_j f_s`` on ``j`` (work-conjugate to ``v_c . t``).

Walls are rigid, frictionless planes with normal stiffness ``Kw``: a disc overlapping wall ``w``
by ``r - |x_a - wall|`` is pushed back with ``Kw * overlap``.

Local non-viscous damping (PFC, YADE): every translational and rotational component of the
resultant is reduced by ``alpha |F|`` against the current velocity, ``F - alpha |F| sign(v)``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class PairForces(NamedTuple):
    """Result of :func:`pair_forces` for M candidate pairs and N particles.

    Attributes
    ----------
    force : ndarray, shape (N, 2)
        Resultant pair force on every particle, N.
    torque : ndarray, shape (N,)
        Resultant pair torque, N m.
    fn : ndarray, shape (M,)
        Normal force (0 for non-overlapping candidates), N.
    fs : ndarray, shape (M,)
        Updated tangential spring force on ``j`` along ``t`` (the new history), N.
    nx, ny : ndarray, shape (M,)
        Components of the unit normals ``n`` from ``i`` to ``j``.
    touching : ndarray of bool, shape (M,)
        Overlapping candidates.
    """

    force: np.ndarray
    torque: np.ndarray
    fn: np.ndarray
    fs: np.ndarray
    nx: np.ndarray
    ny: np.ndarray
    touching: np.ndarray

    @property
    def normal(self) -> np.ndarray:
        """Unit normals, shape (M, 2)."""
        return np.column_stack([self.nx, self.ny])


def pair_forces(x: np.ndarray, v: np.ndarray, w: np.ndarray, ci: np.ndarray, cj: np.ndarray,
                ri: np.ndarray, rj: np.ndarray, fs_old: np.ndarray,
                kn: float, ks: float, mu: float, dt: float) -> PairForces:
    """Linear contact forces over a candidate pair list (module docstring).

    Parameters
    ----------
    x : ndarray, shape (N, 2)
        Positions at which forces are evaluated, m.
    v : ndarray, shape (N, 2)
        Velocities that carried the particles to ``x`` during the last step, m/s.
    w : ndarray, shape (N,)
        Angular velocities over the same step, rad/s.
    ci, cj : ndarray of int64, shape (M,)
        Candidate pairs, ``ci < cj``.
    ri, rj : ndarray, shape (M,)
        Their radii, m.
    fs_old : ndarray, shape (M,)
        Tangential spring forces of the candidates before this step, N.
    kn, ks : float
        Contact stiffnesses, N/m.
    mu : float
        Friction coefficient.
    dt : float
        Timestep, s.
    """
    n = len(x)
    xs, ys = x[:, 0], x[:, 1]
    dx = xs.take(cj) - xs.take(ci)
    dy = ys.take(cj) - ys.take(ci)
    dist = np.sqrt(dx * dx + dy * dy)
    nx, ny = dx / dist, dy / dist
    overlap = ri + rj - dist
    touching = overlap > 0.0
    fn = np.where(touching, kn * overlap, 0.0)
    ai = ri - 0.5 * overlap
    aj = rj - 0.5 * overlap
    vx, vy = v[:, 0], v[:, 1]
    # t = (-ny, nx)
    vt = (ny * (vx.take(ci) - vx.take(cj)) + nx * (vy.take(cj) - vy.take(ci))
          - aj * w.take(cj) - ai * w.take(ci))
    cap = mu * fn
    fs = np.where(touching, np.clip(fs_old - ks * dt * vt, -cap, cap), 0.0)
    fx = fn * nx - fs * ny
    fy = fn * ny + fs * nx
    force = np.empty((n, 2))
    force[:, 0] = np.bincount(cj, fx, n) - np.bincount(ci, fx, n)
    force[:, 1] = np.bincount(cj, fy, n) - np.bincount(ci, fy, n)
    torque = -(np.bincount(ci, fs * ai, n) + np.bincount(cj, fs * aj, n))
    return PairForces(force, torque, fn, fs, nx, ny, touching)


def wall_overlap(x: np.ndarray, radii: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Overlap of every disc with every wall ``w = 2a + s``, m, shape (N, 4); <= 0: no contact."""
    out = np.empty((len(radii), 4))
    out[:, 0] = radii - (x[:, 0] - box[0, 0])
    out[:, 1] = radii - (box[0, 1] - x[:, 0])
    out[:, 2] = radii - (x[:, 1] - box[1, 0])
    out[:, 3] = radii - (box[1, 1] - x[:, 1])
    return out


def wall_candidates(x: np.ndarray, radii: np.ndarray, box: np.ndarray,
                    skin: float) -> tuple[np.ndarray, np.ndarray]:
    """(disc, wall) pairs with a gap below ``skin``, as two int64 arrays of shape (K,)."""
    disc, wall = np.nonzero(wall_overlap(x, radii, box) > -skin)
    return disc.astype(np.int64), wall.astype(np.int64)


def wall_forces(x: np.ndarray, radii: np.ndarray, box: np.ndarray, kw: float,
                candidates: tuple[np.ndarray, np.ndarray] | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forces of the four frictionless walls.

    Parameters
    ----------
    x : ndarray, shape (N, 2)
        Positions, m.
    radii : ndarray, shape (N,)
        m.
    box : ndarray, shape (2, 2)
        Wall positions, m.
    kw : float
        Wall stiffness, N/m.
    candidates : (disc, wall) int arrays of shape (K,), optional
        The (disc, wall ``w = 2a + s``) pairs that may touch (default: all), see
        :func:`wall_candidates`.

    Returns
    -------
    force : ndarray, shape (N, 2)
        Wall force on every disc, N.
    wall_force : ndarray, shape (4,)
        Total normal force each wall carries (compression positive), N.
    n_contacts : ndarray of int64, shape (4,)
        Discs touching each wall.
    """
    n = len(radii)
    if candidates is None:
        disc, wall = np.repeat(np.arange(n), 4), np.tile(np.arange(4), n)
    else:
        disc, wall = candidates
    axis = wall >> 1
    sign = 1.0 - 2.0 * (wall & 1)                   # +1: lo wall pushes +a; -1: hi wall pushes -a
    ov = radii.take(disc) - sign * (x[disc, axis] - box.ravel().take(wall))
    f = kw * np.maximum(ov, 0.0)
    force = np.bincount(2 * disc + axis, sign * f, 2 * n).reshape(n, 2)
    return force, np.bincount(wall, f, 4), np.bincount(wall, ov > 0.0, 4).astype(np.int64)


def local_damping(force: np.ndarray, velocity: np.ndarray, alpha: float) -> np.ndarray:
    """``force - alpha |force| sign(velocity)``, component by component (any shape)."""
    if alpha == 0.0:
        return force
    return force - alpha * np.abs(force) * np.sign(velocity)


def critical_timestep(masses: np.ndarray, k_max: float) -> float:
    """Timestep scale ``sqrt(m_min / k_max)``, s.

    A dense 2D assembly with coordination ~4 is stable under leapfrog for ``dt`` below about
    ``0.5 sqrt(m / k)`` (rotational modes of discs, ``I = m r^2 / 2``, are the stiffest); the
    engine multiplies this scale by a safety factor (default 0.2).
    """
    return float(math.sqrt(float(np.min(masses)) / k_max))
