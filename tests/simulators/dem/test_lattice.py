"""Square (cubic) lattice between walls: exact chain stiffness, zero lateral coupling.

A column of ``n`` touching particles between two walls is ``n - 1`` contact springs Kn and two
wall springs Kw in series; with ``Kw = 2 Kn`` its stiffness is exactly ``Kn / n``. With ``m``
columns of spacing ``2r`` the axial stress per strain is therefore
``m (Kn/n) (n 2r) / (m 2r) = Kn`` in 2D (per unit thickness) and ``Kn / (2r)`` in 3D, for any
``n``; the aligned columns exert no lateral force at all.
"""

import itertools

import numpy as np
import pytest

from simulators.dem.simulator import NumbaDEM
from simulators.packing import Material, Packing
from simulators.spec import TestParams

KN, R = 1e8, 0.1


def lattice(dim, counts):
    idx = np.array(list(itertools.product(*[range(c) for c in counts])), float)
    pos = (2 * idx + 1) * R
    box = np.array([[0.0, 2 * R * c] for c in counts])
    return Packing(positions=pos, radii=np.full(len(pos), R), box=box,
                   material=Material(kn=KN, ks=5e7, friction=1.0, wall_kn=2 * KN), stress=0.0)


@pytest.mark.parametrize("dim,counts", [(2, (5, 7)), (3, (3, 3, 5))])
@pytest.mark.parametrize("test", ["fixed_lateral", "constant_stress"])
def test_square_lattice_chain_stiffness(dim, counts, test):
    p = lattice(dim, counts)
    params = TestParams(kn=KN, ks=5e7, wall_kn=2 * KN, stress=0.0, strain=1e-4, unload=True,
                        options={"load_time": 160.0})  # 4x slower than default: exactness to 1e-3
    res = NumbaDEM().run_test(p, test, params)
    exact = KN if dim == 2 else KN / (2 * R)
    assert res.slope == pytest.approx(exact, rel=1e-3)
    assert res.slope_unload == pytest.approx(exact, rel=1e-3)
    assert res.returned
    # no lateral coupling: the lateral walls feel nothing and do not move
    peak = float(np.max(np.abs(res.axial_stress)))
    assert np.max(np.abs(res.lateral_stress)) <= 1e-12 * peak
    assert np.max(np.abs(res.lateral_strain)) <= 1e-12
    assert res.lateral_ratio == pytest.approx(0.0, abs=1e-9)
    # the walls reached the target strain (and came back on unloading)
    assert res.axial_strain[res.n_loading - 1] == pytest.approx(params.strain, rel=0.05)
    assert abs(res.axial_strain[-1]) < 1e-3 * params.strain


def test_lattice_retest_at_other_stiffness():
    """Packing stored at Kn, tested at 2 Kn (stiffness ramp at zero stress): slope 2 Kn exactly."""
    p = lattice(2, (5, 7))
    params = TestParams(kn=2 * KN, ks=5e7, wall_kn=4 * KN, stress=0.0, strain=1e-4,
                        options={"load_time": 160.0})
    res = NumbaDEM().run_test(p, "fixed_lateral", params)
    assert res.extra["ramp_steps"] > 0
    assert res.slope == pytest.approx(2 * KN, rel=1e-3)
