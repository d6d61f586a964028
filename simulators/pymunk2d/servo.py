"""Servo-controlled walls (PFC's wall servo mechanism) and wall measurements, 2D.

A servo wall moves so as to bring the normal force it carries to a target force. PFC writes the
wall velocity as ``u = G (sigma_measured - sigma_target)`` with the gain
``G = alpha A / (k_n N_c dt)``; per step this is an inward displacement

    ``du = alpha (F_target - F) / (N_c k_w)``,

the move that would remove the fraction ``alpha`` of the force error if the discs touching the
wall did not move. ``du`` is capped by ``max_step`` (and is ``+max_step`` while no disc touches).

Measurement conventions (simulators/results.py): the stress on a wall is its normal force divided
by its *current* face length (2D, unit thickness): ``L_y`` for the walls normal to x, ``L_x`` for
those normal to y. In the constant-stress test the servo holds the lateral *stress*, so its target
force ``sigma * L_y`` follows the current face length.
"""

from __future__ import annotations

import numpy as np


def face_lengths(box: np.ndarray) -> np.ndarray:
    """Face length of each wall ``w = 2a + s``, m, shape (4,)."""
    lx, ly = box[0, 1] - box[0, 0], box[1, 1] - box[1, 0]
    return np.array([ly, ly, lx, lx])


def wall_stresses(box: np.ndarray, wall_force: np.ndarray) -> np.ndarray:
    """Normal stress on each wall, Pa, shape (4,)."""
    return wall_force / face_lengths(box)


def servo_step(wall_force: np.ndarray, target_force: np.ndarray, n_contacts: np.ndarray,
               kw: float, gain: float, max_step: float) -> np.ndarray:
    """Inward displacement of each servo wall for the next step, m (module docstring).

    Parameters
    ----------
    wall_force, target_force : ndarray, shape (W,)
        Measured and wanted normal force, N.
    n_contacts : ndarray of int, shape (W,)
        Discs touching each wall.
    kw : float
        Wall stiffness, N/m.
    gain : float
        alpha, the fraction of the force error removed per step (PFC: 0.5 or less).
    max_step : float
        Largest wall displacement per step, m.
    """
    err = np.asarray(target_force, float) - np.asarray(wall_force, float)
    k = np.asarray(n_contacts, float) * kw
    du = np.where(k > 0, gain * err / np.where(k > 0, k, 1.0), np.sign(err) * max_step)
    return np.clip(du, -max_step, max_step)


def wall_velocity(inward: np.ndarray, dt: float) -> np.ndarray:
    """Wall velocities (2, 2), m/s, from inward displacements per step (4,), m."""
    u = np.asarray(inward, float) / dt
    return np.array([[u[0], -u[1]], [u[2], -u[3]]])
