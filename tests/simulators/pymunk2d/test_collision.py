"""Two discs colliding in the pymunk engine, no damping.

Head-on, the normal spring makes a half oscillation of the reduced mass ``m/2``: contact lasts
``pi sqrt(m_eff / Kn)`` and the restitution is 1 (issue 3's check, passed by both engines).
Oblique, with friction, linear and angular momentum are conserved exactly (the pair torques
``-a_i fs - a_j fs`` balance the moment ``|d| fs`` of the shear force because ``a_i + a_j = |d|``).
"""

import math

import numpy as np
import pytest

from simulators.packing import Material, Packing
from simulators.pymunk2d.world import World

R, KN = 0.1, 1e8
STILL = np.zeros((2, 2))


def _two_discs(v0, offset=0.0, mu=0.5, spins=(0.0, 0.0)):
    mat = Material(kn=KN, ks=0.5 * KN, friction=mu, damping=0.0)
    return Packing(positions=[[0.0, 0.0], [2 * R + 1e-3, offset]], radii=[R, R],
                   box=[[-5.0, 5.0], [-5.0, 5.0]], material=mat, stress=0.0,
                   velocities=[[0.5 * v0, 0.0], [-0.5 * v0, 0.0]], spins=np.array(spins)[:, None])


def test_head_on_duration_and_restitution():
    pk = _two_discs(1.0)
    m = pk.masses[0]
    t_contact = math.pi * math.sqrt(0.5 * m / KN)
    dt = t_contact / 1000
    world = World(pk, pk.material, dt, skin=0.02)
    gaps = []
    for _ in range(3000):
        x, _, _ = world.bodies.state()
        gaps.append(np.linalg.norm(x[1] - x[0]) - 2 * R)
        world.step(STILL)
    g = np.array(gaps)
    inside = np.flatnonzero(g < 0)
    a, b = inside[0], inside[-1]
    assert b < len(g) - 1, "the discs must have separated"
    t_in = (a - 1 + g[a - 1] / (g[a - 1] - g[a])) * dt       # linear interpolation of the gap
    t_out = (b + g[b] / (g[b] - g[b + 1])) * dt
    _, v, w = world.bodies.state()
    assert (t_out - t_in) / t_contact == pytest.approx(1.0, abs=1e-3)
    restitution = (v[1, 0] - v[0, 0]) / 1.0
    assert restitution == pytest.approx(1.0, abs=1e-3)
    np.testing.assert_allclose(w, 0.0, atol=1e-12)


def test_oblique_frictional_collision_conserves_momenta():
    pk = _two_discs(2.0, offset=0.08, mu=0.3, spins=(5.0, -3.0))
    m, inertia = pk.masses, pk.inertias
    world = World(pk, pk.material, 1e-5, skin=0.02)

    def momenta():
        x, v, w = world.bodies.state()
        p = (m[:, None] * v).sum(axis=0)
        ang = float(np.sum(m * (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0]) + inertia * w))
        return p, ang, w.copy()

    p0, l0, w0 = momenta()
    for _ in range(3000):
        world.step(STILL)
    p1, l1, w1 = momenta()
    assert not np.allclose(w1, w0), "friction must have changed the spins"
    np.testing.assert_allclose(p1, p0, atol=1e-9 * np.abs(m[0] * 2.0))
    assert l1 == pytest.approx(l0, rel=1e-9, abs=1e-9)
