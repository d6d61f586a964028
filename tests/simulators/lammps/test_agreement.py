"""LAMMPS against numba on the same packings, the quasi-static rate, and 1 against 2 MPI ranks.

The packings are the suite's numba-compacted ones (200 discs, 250 spheres), with their stored
tangential springs, which the LAMMPS engine writes into LAMMPS before the tests
(simulators/lammps/history.py; without them E would differ by 0.5-0.9% and nu by 0.003).
"""

import numpy as np
import pytest

pytest.importorskip("lammps")

from simulators.dem.simulator import NumbaDEM  # noqa: E402
from simulators.lammps.simulator import LammpsDEM  # noqa: E402
from simulators.measure import measure_elastic  # noqa: E402
from simulators.spec import TestParams  # noqa: E402

PARAMS = TestParams(kn=1e8, ks=5e7, strain=5e-4)


@pytest.fixture(scope="module")
def lammps2d(packing2d):
    return measure_elastic(LammpsDEM(), packing2d, PARAMS)


@pytest.fixture(scope="module")
def lammps3d(packing3d):
    return measure_elastic(LammpsDEM(), packing3d, PARAMS)


@pytest.mark.parametrize("dim", [2, 3])
def test_numba_and_lammps_agree(dim, packing2d, packing3d, lammps2d, lammps3d):
    """Same packing, strain and rate: E within 1%, nu within 0.005 (measured: 0.1% and 0.001)."""
    p, lm = (packing2d, lammps2d) if dim == 2 else (packing3d, lammps3d)
    nb = measure_elastic(NumbaDEM(), p, PARAMS)
    assert lm.constant.extra["shear_history"].startswith("carried in")
    assert lm.E == pytest.approx(nb.E, rel=0.01)
    assert abs(lm.nu - nb.nu) < 0.005
    assert abs(lm.nu_direct - nb.nu_direct) < 0.005
    # the same default rate (from the re-equilibrated height) and time step, one shared re-equilibration, the result's records
    assert lm.constant.extra["strain_rate"] == pytest.approx(nb.constant.extra["strain_rate"], rel=1e-4)
    assert lm.constant.extra["dt"] == pytest.approx(nb.constant.extra["dt"], rel=1e-12)
    assert lm.fixed.extra["shared_equilibrium"] and lm.fixed.extra["equilibrium_steps"] == 0
    assert lm.constant.extra["lammps_version"] >= 20250722 and lm.constant.extra["ranks"] == 1
    assert lm.constant.wall_time > 0 and lm.fixed.wall_time > 0  # timed (how long depends on the machine)
    # the contact list of the tested state is the one its geometry implies
    c = lm.constant.contacts
    assert c.n == lm.stats.n_contacts and np.all(c.i < c.j) and np.all(c.normal_force > 0)
    ov = p.radii[c.i] + p.radii[c.j] - np.linalg.norm(c.branch, axis=1)
    assert c.normal_force == pytest.approx(1e8 * ov, rel=1e-9)
    shear = np.linalg.norm(c.shear_force, axis=1)
    assert np.all(shear <= 1.0 * c.normal_force * (1 + 1e-9)) and shear.max() > 0


def test_rate_dependence_is_numba_s_and_quasi_static(packing2d, lammps2d):
    """The damping is numba's, so is the rate dependence; halving a slow rate changes E, nu < 0.5%.

    On this small packing (14 diameters across) halving the *default* rate raises E by 0.5% in
    both engines (numba 0.51%, LAMMPS 0.55%: the default rate is numba's, tuned on case 1); from
    half to a quarter of it E and nu move by 0.01-0.2%.
    """
    half = measure_elastic(LammpsDEM(), packing2d, PARAMS.replace(options={"load_time": 80.0}))
    quarter = measure_elastic(LammpsDEM(), packing2d, PARAMS.replace(options={"load_time": 160.0}))
    assert half.constant.extra["strain_rate"] == pytest.approx(0.5 * lammps2d.constant.extra["strain_rate"])
    assert quarter.E == pytest.approx(half.E, rel=0.005) and quarter.nu == pytest.approx(half.nu, rel=0.005)
    nb = measure_elastic(NumbaDEM(), packing2d, PARAMS)
    nb_half = measure_elastic(NumbaDEM(), packing2d, PARAMS.replace(options={"load_time": 80.0}))
    assert half.E / lammps2d.E == pytest.approx(nb_half.E / nb.E, abs=0.002)


@pytest.mark.parametrize("dim", [2, 3])
def test_one_and_two_ranks_agree(dim, packing2d, packing3d, lammps2d, lammps3d):
    """1 against 2 MPI ranks on the same packing differ by rounding only, amplified by the dynamics.

    The rank count changes only the order of floating-point sums (forces over neighbours, wall
    forces over ranks). These dynamic tests amplify rounding: the same packing on one rank, with
    every position changed by 1e-14 (relative), moves the figures by as much as the rank count
    does. Measured on these packings (2D / 3D): ranks E 1.4e-4 / 3.1e-4, nu 1e-4 / 1.5e-3 apart;
    the 1e-14 twin E 4e-5 / 1.6e-4, nu 4e-4 / 1.2e-3; numba's own 1e-14 twin E 2.6e-4 / 3.0e-4,
    nu 1.8e-3 / 9.5e-4. So the issue's 1e-4 holds where nothing is chaotic (the lattice on two
    ranks, to 1e-9: test_physics) and here only down to the dynamics' own rounding floor, which
    this test measures alongside: nu, read off two slopes through Eq. 26/27, carries about 5x the
    fixed-lateral slope's noise (docs/lammps.md, "Ranks and rounding").
    """
    p, one = (packing2d, lammps2d) if dim == 2 else (packing3d, lammps3d)
    two = measure_elastic(LammpsDEM(), p, PARAMS.replace(options={"ranks": 2}))
    assert two.constant.extra["ranks"] == 2
    assert two.stats.n_contacts == pytest.approx(one.stats.n_contacts, abs=2)
    rng = np.random.default_rng(dim)
    twin = measure_elastic(LammpsDEM(), p.replace(positions=p.positions * (1 + 1e-14 * rng.standard_normal(p.positions.shape))),
                           PARAMS)
    ranks = np.abs([two.E / one.E - 1, two.nu / one.nu - 1])
    floor = np.abs([twin.E / one.E - 1, twin.nu / one.nu - 1])
    # the floor is real: 1e-14 in, at least 1e-7 out (measured 4e-5 .. 1.2e-3) ...
    assert floor.max() > 1e-7
    # ... and the rank count moves E and nu within the floor's order (the test that matters: both are
    # rounding amplified by the same dynamics, so the bound scales with what this machine measures) ...
    assert ranks.max() < 10 * floor.max() + 1e-4
    # ... and far inside what a user compares engines at (1% in E and nu). Measured: E up to 3.1e-4,
    # nu up to 1.5e-3 (Intel Xeon) and 3.15e-3 (AMD EPYC): the bounds keep 3-10x from every one
    assert ranks[0] < 3e-3 and ranks[1] < 1e-2
