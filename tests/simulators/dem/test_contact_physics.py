"""Contact physics of the numba DEM against closed forms (issue 3, 'must be shown by tests')."""

import math

import numpy as np
import pytest

from simulators.dem.options import resolve
from simulators.dem.state import DEMState
from simulators.errors import BlowUpError
from simulators.packing import Material

KN = 1e8


def _pair(dim, r1, r2, v, opts=None, material=None):
    x = np.zeros((2, dim))
    x[0, 0], x[1, 0] = -r1 - 0.01, r2 + 0.01
    box = np.array([[-5.0, 5.0]] * dim)
    mat = material or Material(kn=KN, ks=5e7, friction=0.5, damping=0.0)
    st = DEMState(x, np.array([r1, r2]), box, mat, resolve(opts or {"dt_safety": 0.004}))
    st.v[0, 0], st.v[1, 0] = v, -v
    return st


@pytest.mark.parametrize("dim", [2, 3])
def test_collision_duration_and_restitution(dim):
    """Undamped head-on collision: duration pi sqrt(m_eff/Kn), restitution 1 (within 1e-3)."""
    r1, r2 = 0.1, 0.15
    st = _pair(dim, r1, r2, 1.0)
    m1, m2 = st.mass
    t_exact = math.pi * math.sqrt(m1 * m2 / (m1 + m2) / KN)
    v_in = st.v[1, 0] - st.v[0, 0]
    ov = []
    for _ in range(int(1.5 * (0.02 / 2.0 + t_exact) / st.dt) + 10):
        st.run(1)
        ov.append(r1 + r2 - (st.x[1, 0] - st.x[0, 0]))
    ov = np.array(ov)
    t = st.dt * np.arange(1, len(ov) + 1)
    inside = np.flatnonzero(ov > 0)
    a, b = inside[0], inside[-1]
    # linear interpolation of the two zero crossings of the overlap
    t_in = t[a - 1] + (t[a] - t[a - 1]) * (-ov[a - 1]) / (ov[a] - ov[a - 1])
    t_out = t[b] + (t[b + 1] - t[b]) * ov[b] / (ov[b] - ov[b + 1])
    assert ov[-1] < 0  # separated again
    assert (t_out - t_in) == pytest.approx(t_exact, rel=1e-3)
    v_out = st.v[1, 0] - st.v[0, 0]
    assert -v_out / v_in == pytest.approx(1.0, abs=1e-3)
    # the head-on collision spins nothing
    assert np.all(st.w == 0)


@pytest.mark.parametrize("dim", [2, 3])
def test_energy_conserved_without_damping_or_friction(dim, packing2d, packing3d):
    """Dense random assembly, no damping, no friction: energy drift < 0.1 % over 1e4 steps.

    The explicit scheme gains a little energy at every contact opening/closing (O(v dt)^2): at
    the default dt_safety = 0.2 (tuned for damped quasi-static runs) a shaken assembly gains
    about 1 % per 1e4 steps, so this test resolves the contacts with dt_safety = 0.05.
    """
    p = packing2d if dim == 2 else packing3d
    mat = p.material.replace(friction=0.0, damping=0.0)
    st = DEMState(p.positions, p.radii, p.box, mat, resolve({"dt_safety": 0.05}))
    rng = np.random.default_rng(5)
    # random velocities with a tenth of the energy the springs hold
    e_el = 0.1 * st.elastic_energy()
    v = rng.normal(size=st.v.shape)
    v *= math.sqrt(e_el / (0.5 * float(np.sum(st.mass[:, None] * v**2))))
    st.v[:] = v

    def energy():
        st.refresh_forces()
        vs = st.v + 0.5 * st.dt * st.fnet / st.mass[:, None]  # synchronise the half-step velocity
        return 0.5 * float(np.sum(st.mass[:, None] * vs**2)) + st.elastic_energy()

    # leapfrog starts from v(-dt/2): shift the given v(0) back by half a step
    st.refresh_forces()
    st.v[:] = v - 0.5 * st.dt * st.fnet / st.mass[:, None]
    e0 = energy()
    st.run(10_000)
    e1 = energy()
    assert abs(e1 - e0) / e0 < 1e-3
    assert st.rebuilds > 1  # the assembly really moved: the neighbour list was rebuilt


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("factor,slides", [(0.999, False), (1.001, True)])
def test_block_slides_exactly_at_coulomb_limit(dim, factor, slides):
    """A non-rotating block pressed on a (nearly flat) fixed body slides iff T > mu Fn."""
    R, r, mu, fn = 1000.0, 0.1, 0.4, 1e4
    x = np.zeros((2, dim))
    x[1, 1] = R + r - fn / KN
    box = np.array([[-1200.0, 1200.0]] * dim)
    mat = Material(kn=KN, ks=5e7, friction=mu, damping=0.7)
    st = DEMState(x, np.array([R, r]), box, mat, resolve({}))
    st.minv[0] = 0.0  # the base is fixed
    st.iinv[:] = 0.0  # the block does not roll
    st.fext[1, 1] = -fn
    st.run(1000)
    for k in range(1, 201):  # ramp the tangential load slowly: no dynamic overshoot
        st.fext[1, 0] = factor * mu * fn * k / 200
        st.run(20)
    st.run(2000)
    x_mid = st.x[1, 0]
    st.run(4000)
    k = np.flatnonzero(st.pj == 1)[0]
    fs = float(np.linalg.norm(st.shear[k]))
    fnk = float(st.fnp[k])
    assert fnk == pytest.approx(fn, rel=1e-3)
    if slides:
        assert st.x[1, 0] - x_mid > 50 * mu * fn / 5e7  # moves far beyond the spring stretch
        assert fs == pytest.approx(mu * fnk, rel=1e-12)  # on the Coulomb limit
    else:
        assert abs(st.x[1, 0] - x_mid) < 1e-9
        assert fs == pytest.approx(factor * mu * fn, rel=1e-3)  # the spring holds the load
        assert fs < mu * fnk


def test_blow_up_raises_named_error_suggesting_smaller_timestep():
    st = _pair(2, 0.1, 0.1, 1.0, opts={"dt_safety": 4.0})
    with pytest.raises(BlowUpError, match="smaller timestep"):
        st.run(2000)
