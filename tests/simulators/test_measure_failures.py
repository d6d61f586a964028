"""Failures are exceptions, never NaN; engine fallbacks are warnings, not only log lines."""

import dataclasses

import pytest

from simulators.diagnostics import elastic_warnings
from simulators.errors import RunError
from simulators.measure import combine, measure_elastic
from simulators.packing import Material
from simulators.registry import get_simulator
from simulators.spec import PackingSpec, RadiusSpec, TestParams


@pytest.fixture(scope="module")
def soft_packing():
    """100 discs compacted to 1 MPa at Kn = 1e7 N/m."""
    spec = PackingSpec(dim=2, n=100, radius=RadiusSpec("mono", 0.1), seed=3,
                       material=Material(kn=1e7, ks=5e6, friction=0.1))
    return get_simulator("numba").make_packing(spec)


@pytest.mark.parametrize("conv", ["paper", "intrinsic", "plane-strain"])
def test_slopes_with_no_real_poisson_ratio_raise_instead_of_nan(packing2d, conv):
    """n = fixed / constant slope < 1 has no real nu (Eq. 27): a RunError naming the slopes."""
    res = get_simulator("linear").run_tests(packing2d, ("constant_stress", "fixed_lateral"),
                                            TestParams(kn=1e8, ks=5e7))
    c, f = res["constant_stress"], res["fixed_lateral"]
    assert combine(c, f, conv).nu == combine(c, f, conv).nu  # the real tests give a number
    bad = dataclasses.replace(f, slope=0.5 * c.slope, extra={**f.extra, "reequilibration_failed": True})
    with pytest.raises(RunError, match=r"no real (E and )?nu.*n = 0\.5.*reequilibration_failed"):
        combine(c, bad, conv)


def test_failed_reequilibration_is_a_warning(soft_packing):
    """Ten times softer than compacted, Ks = 300 Kn: the linear engine finds no equilibrium nearby,
    falls back to the packing's own forces, and the result's warnings say so.

    Measured (AMD EPYC) after the 60 Newton steps: unbalanced-force ratio 0.025, 2.5 times
    NEAR_EQUILIBRIUM (1e-2), above which the engine falls back; at Ks = 100 Kn it was 0.0147, 1.5
    times the limit (both the same to 1e-12 with OpenBLAS's SkylakeX and Sandybridge kernels)."""
    res = measure_elastic(get_simulator("linear"), soft_packing, TestParams(kn=1e6, ks=3e8, strain=1e-4))
    assert res.constant.extra.get("reequilibration_failed")
    codes = [w.code for w in elastic_warnings(res, friction=1.0, kn=1e6)]
    assert "reequilibration_failed" in codes


def test_stalled_reequilibration_is_a_warning(packing3d):
    """Fifteen times softer than compacted (Kn = 6.7e6, Ks = Kn / 6): the 250-sphere packing's
    re-equilibration stalls between the tolerance 1e-4 and 1e-2 (measured: 2.5e-4 after 34 Newton
    steps); the engine tests its best state, and the result's warnings say so."""
    kn = 1e8 / 15
    res = measure_elastic(get_simulator("linear"), packing3d, TestParams(kn=kn, ks=kn / 6, strain=1e-4), "3d")
    extra = res.constant.extra
    assert extra.get("reequilibration_unconverged") and extra["reequilibrated"]
    assert 1e-4 < extra["unbalanced"] < 1e-2
    codes = [w.code for w in elastic_warnings(res, friction=1.0, kn=kn)]
    assert "reequilibration_unconverged" in codes
