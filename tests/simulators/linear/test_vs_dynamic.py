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


@pytest.mark.xfail(strict=True, reason=(
    "numba engine retest: switching Kn 1e8 -> 2.5e8 multiplies every normal force by 2.5 at once; "
    "the re-equilibration then dilates the packing (porosity 0.170 -> 0.186, coordination "
    "3.73 -> 2.97 measured), so its slopes are those of another, looser packing"))
def test_retest_with_other_stiffness_agrees(packing):
    """Calibration retest: the packing compacted at Kn = 1e8 tested at Kn = 2.5e8, Ks = 5e7."""
    params = TestParams(kn=2.5e8, ks=5e7, stress=1e6, strain=1e-4)
    lin = measure_elastic(LinearResponse(), packing, params, "intrinsic")
    dyn = measure_elastic(NumbaDEM(), packing, params.replace(options={"load_time": 160.0}), "intrinsic")
    assert lin.E == pytest.approx(dyn.E, rel=0.02)
    assert lin.nu_direct == pytest.approx(dyn.nu_direct, rel=0.02)
