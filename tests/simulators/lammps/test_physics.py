"""The LAMMPS engine's contact physics against closed forms and the numba engine (issue 13).

Every test runs the real LAMMPS through the engine's worker process.
"""

import itertools
import math

import numpy as np
import pytest

pytest.importorskip("lammps")

from simulators.dem.options import resolve as numba_options  # noqa: E402
from simulators.dem.state import DEMState  # noqa: E402
from simulators.lammps.simulator import LammpsDEM, trajectory  # noqa: E402
from simulators.packing import Material, Packing  # noqa: E402
from simulators.spec import TestParams  # noqa: E402

KN, KS, R = 1e8, 5e7, 0.1


def _pair(dim, r1, r2, x1, v0, v1, mu):
    x = np.zeros((2, dim))
    x[0, 0], x[1, 0] = -r1 - x1, r2 + x1
    v = np.zeros((2, dim))
    v[0, : len(v0)], v[1, : len(v1)] = v0, v1
    return Packing(positions=x, radii=np.array([r1, r2]), box=np.array([[-5.0, 5.0]] * dim),
                   material=Material(kn=KN, ks=KS, friction=mu, damping=0.0), stress=0.0, velocities=v)


@pytest.mark.parametrize("dim", [2, 3])
def test_collision_duration_and_restitution(dim):
    """Undamped head-on collision: duration pi sqrt(m_eff/Kn), restitution 1 (within 1e-3)."""
    r1, r2 = 0.1, 0.15
    p = _pair(dim, r1, r2, 0.01, (1.0,), (-1.0,), 0.5)
    m1, m2 = p.masses
    t_exact = math.pi * math.sqrt(m1 * m2 / (m1 + m2) / KN)
    dt = 0.004 * math.sqrt(min(m1, m2) / KN)
    n = int(1.5 * (0.02 / 2.0 + t_exact) / dt) + 10
    tr = trajectory(p, n, 1, {"dt": dt})
    ov = r1 + r2 - (tr["x"][:, 1, 0] - tr["x"][:, 0, 0])
    t = dt * np.arange(1, len(ov) + 1)
    inside = np.flatnonzero(ov > 0)
    a, b = inside[0], inside[-1]
    t_in = t[a - 1] + (t[a] - t[a - 1]) * (-ov[a - 1]) / (ov[a] - ov[a - 1])
    t_out = t[b] + (t[b + 1] - t[b]) * ov[b] / (ov[b] - ov[b + 1])
    assert ov[-1] < 0
    assert (t_out - t_in) == pytest.approx(t_exact, rel=1e-3)
    v_out = tr["v"][-1, 1, 0] - tr["v"][-1, 0, 0]
    assert -v_out / -2.0 == pytest.approx(1.0, abs=1e-3)
    assert np.all(tr["omega"][-1] == 0)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("mu", [10.0, 0.3], ids=["sticks", "slides"])
def test_tangential_spring_is_ours(dim, mu):
    """Oblique collision: LAMMPS's linear_history spring is the numba engine's Ks with its cap.

    The tangential velocity and spin left by the collision are the integral of the tangential
    force; they agree with numba to 1e-3 (measured 8e-5: LAMMPS's relative velocity uses the
    radii where numba uses the contact arms r - delta/2, delta/r = 3e-5 here). A different
    spring (Ks/2, 2 Ks, another cap) changes them by tens of percent.
    """
    p = _pair(dim, R, R, 1e-5, (0.01, -0.01), (-0.01, 0.01), mu)
    dt = 0.01 * math.sqrt(p.masses.min() / KN)
    n = int((2e-5 / 0.02 + 1.5 * math.pi * math.sqrt(p.masses[0] / 2 / KN)) / dt)
    tr = trajectory(p, n, n, {"dt": dt})
    st = DEMState(p.positions, p.radii, p.box, p.material, numba_options({"dt": dt}))
    st.v[:] = p.velocities
    st.run(n)
    st.refresh_forces()
    v_numba = st.v + 0.5 * dt * st.fnet / st.mass[:, None]  # full-step velocity, as LAMMPS's
    w_lammps = tr["omega"][-1][:, 2]  # the collision is in the x-y plane: spins about z
    w_numba = st.w[:, 0] if dim == 2 else st.w[:, 2]
    assert tr["v"][-1][1, 1] == pytest.approx(v_numba[1, 1], rel=1e-3)
    assert w_lammps == pytest.approx(w_numba, rel=1e-3)
    assert abs(w_numba[0]) > 0.05  # the collision really spun the particles


def lattice(dim, counts):
    idx = np.array(list(itertools.product(*[range(c) for c in counts])), float)
    pos = (2 * idx + 1) * R
    box = np.array([[0.0, 2 * R * c] for c in counts])
    return Packing(positions=pos, radii=np.full(len(pos), R), box=box,
                   material=Material(kn=KN, ks=KS, friction=1.0, wall_kn=2 * KN), stress=0.0)


@pytest.mark.parametrize("dim,counts", [(2, (5, 7)), (3, (3, 3, 5))])
def test_square_lattice_chain_stiffness_on_one_and_two_ranks(dim, counts):
    """Columns between walls of stiffness 2 Kn: slope exactly Kn (2D) or Kn/2r (3D), no lateral
    coupling, both tests and unloading; the same numbers on two MPI ranks (nothing chaotic here)."""
    p = lattice(dim, counts)
    params = TestParams(kn=KN, ks=KS, wall_kn=2 * KN, stress=0.0, strain=1e-4, unload=True,
                        options={"load_time": 160.0})
    exact = KN if dim == 2 else KN / (2 * R)
    one = LammpsDEM().run_tests(p, ("fixed_lateral", "constant_stress"), params)
    two = LammpsDEM().run_tests(p, ("fixed_lateral", "constant_stress"),
                                params.replace(options={"load_time": 160.0, "ranks": 2}))
    for name, res in one.items():
        assert res.slope == pytest.approx(exact, rel=1e-3)
        # the unloading branch rings with the load time (2D, measured on AMD EPYC: -1.6e-3 at
        # load_time 80, +6.8e-4 at 160, -1.3e-4 at 320; 3D 3e-5 at 160): 1e-3 sat on the 6.8e-4
        assert res.slope_unload == pytest.approx(exact, rel=2e-3)
        assert res.returned
        peak = float(np.max(np.abs(res.axial_stress)))
        assert np.max(np.abs(res.lateral_stress)) <= 1e-9 * peak
        assert np.max(np.abs(res.lateral_strain)) <= 1e-12
        assert res.axial_strain[res.n_loading - 1] == pytest.approx(params.strain, rel=0.05)
        assert abs(res.axial_strain[-1]) < 1e-3 * params.strain
        assert res.extra["ranks"] == 1 and two[name].extra["ranks"] == 2
        assert two[name].slope == pytest.approx(res.slope, rel=1e-9)


def test_lattice_retest_at_other_stiffness():
    """Packing stored at Kn, tested at 2 Kn (Kn, Kw ramped at zero stress): slope 2 Kn exactly."""
    p = lattice(2, (5, 7))
    params = TestParams(kn=2 * KN, ks=KS, wall_kn=4 * KN, stress=0.0, strain=1e-4,
                        options={"load_time": 160.0})
    res = LammpsDEM().run_test(p, "fixed_lateral", params)
    assert res.extra["ramp_steps"] > 0
    assert res.slope == pytest.approx(2 * KN, rel=1e-3)
