"""A prestressed square lattice between walls, compressed along y, in the pymunk engine.

Geometry (derived here): ``nx x ny`` discs of radius r at spacing ``s`` carry the contact force
``F0 = Kn (2r - s)`` and, with wall stiffness ``Kw = 2 Kn``, touch the walls with overlap
``(2r - s)/2`` when the box is ``nx s x ny s``: the confining stress is ``sigma0 = F0 / s``.
A column is ``ny - 1`` contact springs Kn in series with two wall springs 2 Kn, i.e. ``ny``
springs Kn: its stiffness is exactly ``Kn / ny`` (each wall contact is half a chain link).

* Static: shortening the box by ``dL`` raises the axial wall force by ``nx (Kn / ny) dL``
  exactly and leaves the lateral wall force unchanged (no lateral coupling).
* ``fixed_lateral``: ``sigma_ax = nx (F0 + Kn s eps) / (nx s) = sigma0 + Kn eps``: slope Kn.
* ``constant_stress``: the lateral servo holds ``sigma0``, i.e. a lateral row force
  ``sigma0 L / ny`` that follows the axial length L, so the lateral walls move out by exactly
  ``eps_lat = -(sigma0 / Kn) eps`` (lateral ratio ``sigma0 / Kn``) and the slope is
  ``(sigma0 + Kn eps) / (1 + sigma0 eps / Kn)`` -> ``Kn (1 - (sigma0/Kn)^2)``.
"""

import numpy as np
import pytest

from simulators.packing import Material, Packing
from simulators.pymunk2d.simulator import PymunkDEM, timestep
from simulators.pymunk2d.world import World
from simulators.spec import TestParams

R, KN, KS, SIGMA0, NX, NY = 0.1, 1e8, 5e7, 1e6, 6, 5


def _lattice():
    s = 2 * R * KN / (KN + SIGMA0)                  # Kn (2r - s) = sigma0 s
    d = 2 * R - s
    xs = (R - d / 2) + np.arange(NX) * s
    ys = (R - d / 2) + np.arange(NY) * s
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    mat = Material(kn=KN, ks=KS, friction=1.0, damping=0.7, wall_kn=2 * KN)
    return Packing(positions=np.column_stack([X.ravel(), Y.ravel()]), radii=np.full(NX * NY, R),
                   box=[[0.0, NX * s], [0.0, NY * s]], material=mat, stress=SIGMA0), s


def test_static_chain_stiffness_is_exact():
    pk, s = _lattice()
    world = World(pk, pk.material, timestep(pk.radii, pk.material, 0.2), skin=0.02)
    f0 = world.step(np.zeros((2, 2))).wall_force
    np.testing.assert_allclose(f0, [NY * KN * (2 * R - s)] * 2 + [NX * KN * (2 * R - s)] * 2, rtol=1e-9)
    dl, n_move = 2e-5, 400
    u = 0.5 * dl / (n_move * world.dt)
    for _ in range(n_move):
        world.step(np.array([[0.0, 0.0], [u, -u]]))
    for _ in range(6000):                              # hold and let the damping settle it
        rep = world.step(np.zeros((2, 2)))
    shortening = NY * s - (world.box[1, 1] - world.box[1, 0])
    # exact up to the rounding of n_move wall updates of a box side of NY s: at most half an ulp each,
    # and the same each step (measured 1.6e-14 m off, rel 8e-10, against the old rel 1e-9)
    assert shortening == pytest.approx(dl, rel=0, abs=2 * n_move * np.spacing(NY * s))
    axial = 0.5 * (rep.wall_force[2] + rep.wall_force[3]) - f0[2]
    assert axial == pytest.approx(NX * KN / NY * dl, rel=1e-6)
    np.testing.assert_allclose(rep.wall_force[:2], f0[:2], rtol=1e-9)


@pytest.fixture(scope="module")
def results():
    pk, s = _lattice()
    params = TestParams(kn=KN, ks=KS, wall_kn=2 * KN, strain=1e-4, options={"load_steps": 8000})
    sim = PymunkDEM()
    return {t: sim.run_test(pk, t, params) for t in ("fixed_lateral", "constant_stress")}, s


def test_fixed_lateral_slope_is_kn_and_lateral_force_constant(results):
    res, s = results
    r = res["fixed_lateral"]
    assert r.slope == pytest.approx(KN, rel=5e-4)
    lateral_force = r.lateral_stress * (NY * s) * (1 - r.axial_strain)   # stress x current face
    np.testing.assert_allclose(lateral_force, NY * SIGMA0 * s, rtol=1e-9)
    assert r.lateral_ratio == 0.0
    assert r.stats.n_contacts == NX * (NY - 1) + NY * (NX - 1)


def test_constant_stress_follower_load(results):
    res, _ = results
    r, f = res["constant_stress"], res["fixed_lateral"]
    assert r.lateral_ratio == pytest.approx(SIGMA0 / KN, rel=1e-3)
    np.testing.assert_allclose(r.lateral_stress, SIGMA0, rtol=1e-6)
    # both tests share the loading transient; their difference is the prestress term alone
    assert (r.slope - f.slope) / KN == pytest.approx(-(SIGMA0 / KN) ** 2, abs=2e-5)
