"""Two engines agreeing: the numba DEM's quasi-static tests against the exact linear response.

Same packing (compacted by the numba engine), same stiffnesses, both tests. The dynamic tests
converge to the linear response as the strain amplitude and the loading rate go to zero: at
strain 1e-4 and a slow rate they agree to about 0.1% (E) and 0.3% (nu) on this packing; at the
default 5e-4 the dynamic secant slopes are about 1% stiffer (contacts forming, geometric
nonlinearity), with no contact sliding in either case (see docs/linear.md).
"""

from __future__ import annotations

import pytest

pytest.importorskip("simulators.dem.simulator")

from simulators.dem.simulator import NumbaDEM  # noqa: E402
from simulators.linear.simulator import LinearResponse  # noqa: E402
from simulators.measure import measure_elastic  # noqa: E402
from simulators.packing import Material  # noqa: E402
from simulators.spec import PackingSpec, RadiusSpec, TestParams  # noqa: E402


@pytest.fixture(scope="module")
def packing():
    spec = PackingSpec(dim=2, n=200, radius=RadiusSpec("uniform", 0.08, 0.12), seed=3,
                       material=Material(kn=1e8, ks=5e7, friction=0.1))
    return NumbaDEM().make_packing(spec)


def test_dynamic_and_linear_agree_on_E_and_nu(packing):
    params = TestParams(kn=1e8, ks=5e7, stress=1e6, strain=1e-4)
    lin = measure_elastic(LinearResponse(), packing, params, "intrinsic")
    dyn = measure_elastic(NumbaDEM(), packing, params.replace(options={"load_time": 160.0}), "intrinsic")
    assert lin.E == pytest.approx(dyn.E, rel=0.02)
    assert lin.nu == pytest.approx(dyn.nu, rel=0.02)
    assert lin.nu_direct == pytest.approx(dyn.nu_direct, rel=0.02)
    assert lin.slope_fixed == pytest.approx(dyn.slope_fixed, rel=0.02)
    assert lin.constant.extra["sliding_at_strain"] == 0


@pytest.mark.parametrize("kn,ks", [(5e7, 2.5e7), (1.3e7, 4.45e6)])
def test_retest_with_other_stiffness_agrees(packing, kn, ks):
    """Calibration retest: the packing compacted at Kn = 1e8 tested at softer contacts.

    Both engines re-equilibrate first (overlaps grow, contacts close: at Kn = 1.3e7 the porosity
    falls from 0.174 to 0.048); keeping the compacted geometry instead would be 7% (Kn / 2) and
    27% (Kn / 7.7) off in E.

    The two re-equilibrations are different paths (damped dynamics against a static Newton
    solve), and a frictional packing's shear springs remember the path: with the same contacts,
    the two states differ. Over packing seeds 1-4 the engines agreed to 1.8% in E and 2.9% in
    nu_direct at Kn / 2 (0.4% and 2.3% at Kn / 7.7), hence the 3% here; compare the 2% agreement
    above, where neither engine re-equilibrates.
    """
    params = TestParams(kn=kn, ks=ks, stress=1e6, strain=1e-4)
    lin = measure_elastic(LinearResponse(), packing, params, "intrinsic")
    dyn = measure_elastic(NumbaDEM(), packing, params.replace(options={"load_time": 160.0}), "intrinsic")
    assert lin.E == pytest.approx(dyn.E, rel=0.03)
    assert lin.nu_direct == pytest.approx(dyn.nu_direct, rel=0.03)


@pytest.mark.xfail(strict=True, reason=(
    "stiffening Kn 1e8 -> 2.5e8 at fixed stress shrinks the overlaps 2.5x; weak contacts open and "
    "the packing rearranges (numba: porosity 0.174 -> 0.188, coordination 3.67 -> 2.96). The "
    "static Newton re-equilibration finds no nearby equilibrium and the linear engine falls back "
    "to the compacted geometry, so it tests a different packing"))
def test_retest_after_large_stiffening_agrees(packing):
    params = TestParams(kn=2.5e8, ks=5e7, stress=1e6, strain=1e-4)
    lin = measure_elastic(LinearResponse(), packing, params, "intrinsic")
    dyn = measure_elastic(NumbaDEM(), packing, params.replace(options={"load_time": 160.0}), "intrinsic")
    assert lin.E == pytest.approx(dyn.E, rel=0.02)
