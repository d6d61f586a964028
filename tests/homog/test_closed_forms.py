"""Property tests of the numpy closed forms (kinematic and static, 2D conventions and 3D)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from homog import kinematic, static
from homog.errors import ConventionError, HomogError, OutOfRangeError

CASES = [(2, cv) for cv in ("paper", "intrinsic", "plane-strain")] + [(3, "3d")]
stiff = st.floats(1e4, 1e10)
ratio01 = st.floats(1e-3, 1.0)
radius = st.floats(1e-3, 2.0)
density = st.floats(0.05, 1e5)
FEW = settings(max_examples=25, deadline=None, derandomize=True)


def _bulk(lam, mu, dim):
    return lam + 2.0 * mu / dim


@pytest.mark.parametrize("mod", [kinematic, static])
@pytest.mark.parametrize("dim,conv", CASES)
@FEW
@given(kn=stiff, q=ratio01, r=radius, rho=density)
def test_inverse_of_forward(mod, dim, conv, kn, q, r, rho):
    E, nu = mod.elastic(kn, q * kn, r, rho, dim, conv)
    kn2, ks2 = mod.invert(E, nu, r, rho, dim, conv)
    assert kn2 == pytest.approx(kn, rel=1e-9)
    assert ks2 == pytest.approx(q * kn, rel=1e-7, abs=1e-9 * kn)


@pytest.mark.parametrize("mod", [kinematic, static])
@pytest.mark.parametrize("dim,conv", CASES)
@FEW
@given(E=st.floats(1e3, 1e11), frac=st.floats(1e-4, 1.0), r=radius, rho=density)
def test_forward_of_inverse(mod, dim, conv, E, frac, r, rho):
    # frac >= 1e-4: at the open lower ends (Ks/Kn -> inf, or -> 5 in plane strain) E is a
    # difference of nearly equal terms and round-off alone spoils 1e-9 agreement
    rng = mod.nu_range(dim, conv)
    lo, hi = rng
    nu = lo + frac * (hi - lo)
    if not rng.contains(nu):
        nu = 0.5 * (lo + hi)
    kn, ks = mod.invert(E, nu, r, rho, dim, conv)
    assert kn > 0 and ks >= 0
    if ks == 0 and mod is static:
        return
    E2, nu2 = mod.elastic(kn, ks, r, rho, dim, conv)
    assert E2 == pytest.approx(E, rel=1e-9)
    assert nu2 == pytest.approx(nu, rel=1e-7, abs=1e-9)


@pytest.mark.parametrize("dim,conv", CASES)
@FEW
@given(kn=stiff, q=st.floats(1e-4, 1.0), r=radius, rho=density)
def test_voigt_bounds_reuss_and_same_bulk(dim, conv, kn, q, r, rho):
    lk, mk = kinematic.lame(kn, q * kn, r, rho, dim)
    ls, ms = static.lame(kn, q * kn, r, rho, dim)
    assert _bulk(lk, mk, dim) == pytest.approx(_bulk(ls, ms, dim), rel=1e-12)
    assert mk >= ms * (1 - 1e-12)
    Ek, _ = kinematic.elastic(kn, q * kn, r, rho, dim, conv)
    Es, _ = static.elastic(kn, q * kn, r, rho, dim, conv)
    assert Ek >= Es * (1 - 1e-12)


@pytest.mark.parametrize("mod", [kinematic, static])
@pytest.mark.parametrize("dim,conv", CASES)
@FEW
@given(kn=stiff, q=ratio01, s=st.floats(1e-3, 1e3), r=radius, rho=density)
def test_E_linear_in_stiffness_nu_unchanged(mod, dim, conv, kn, q, s, r, rho):
    E1, nu1 = mod.elastic(kn, q * kn, r, rho, dim, conv)
    E2, nu2 = mod.elastic(s * kn, s * q * kn, r, rho, dim, conv)
    assert E2 == pytest.approx(s * E1, rel=1e-10)
    assert nu2 == pytest.approx(nu1, rel=1e-9, abs=1e-12)


def test_ks_equals_kn_gives_zero_poisson_and_equal_solutions():
    for dim, conv in CASES:
        Ek, nuk = kinematic.elastic(1e8, 1e8, 0.1, 30.0, dim, conv)
        Es, nus = static.elastic(1e8, 1e8, 0.1, 30.0, dim, conv)
        assert nuk == pytest.approx(0.0, abs=1e-12) and nus == pytest.approx(0.0, abs=1e-12)
        assert Ek == pytest.approx(Es)


def test_known_values_3d():
    # c = rho r^2 = 24 * 0.0625 = 1.5; Kn = 1e8, Ks = 5e7 (k = 1/2):
    # kinematic E = 4 c Kn (2 + 3k)/(3 (4 + k)) = 4*1.5e8*3.5/13.5, nu = 0.5/4.5
    E, nu = kinematic.elastic(1e8, 5e7, 0.25, 24.0, 3)
    assert E == pytest.approx(4 * 1.5e8 * 3.5 / 13.5) and nu == pytest.approx(1 / 9)
    # static E = 20 c Kn k/(3 (2 + 3k)) = 20*1.5e8*0.5/10.5, nu = 0.5/3.5
    E, nu = static.elastic(1e8, 5e7, 0.25, 24.0, 3)
    assert E == pytest.approx(20 * 1.5e8 * 0.5 / 10.5) and nu == pytest.approx(1 / 7)


@pytest.mark.parametrize("mod", [kinematic, static])
@pytest.mark.parametrize("dim,conv", CASES)
def test_rejects_nu_outside_range(mod, dim, conv):
    rng = mod.nu_range(dim, conv)
    for bad in (rng.hi + 1e-3, rng.lo - 1e-3, float("nan")):
        with pytest.raises(OutOfRangeError, match=r"nu = .* valid range"):
            mod.invert(1e7, bad, 0.1, 30.0, dim, conv)
    if not rng.hi_closed:
        with pytest.raises(OutOfRangeError):
            mod.invert(1e7, rng.hi, 0.1, 30.0, dim, conv)


def test_kinematic_3d_limit_is_one_quarter():
    kn, ks = kinematic.invert(1e7, 0.25, 0.25, 24.0, 3)
    assert ks == 0.0 and kn > 0
    with pytest.raises(OutOfRangeError, match=r"\(-1, 0\.25\]"):
        kinematic.invert(1e7, 0.26, 0.25, 24.0, 3)
    assert tuple(kinematic.nu_range(3)) == (-1.0, 0.25)
    assert kinematic.nu_range(2, "paper").hi == pytest.approx((math.sqrt(73) - 1) / 36)


@pytest.mark.parametrize("mod", [kinematic, static])
def test_rejects_bad_inputs(mod):
    good = dict(kn=1e8, ks=5e7, radius=0.1, contact_density=30.0, dim=2)
    for key, bad in [("kn", -1.0), ("kn", 0.0), ("ks", -1.0), ("kn", float("nan")), ("radius", 0.0),
                     ("radius", -0.1), ("contact_density", 0.0), ("contact_density", float("inf"))]:
        with pytest.raises(OutOfRangeError, match=key):
            mod.elastic(**dict(good, **{key: bad}))
    with pytest.raises(OutOfRangeError, match="dim"):
        mod.elastic(**dict(good, dim=4))
    with pytest.raises(ConventionError, match="convention"):
        mod.elastic(**good, convention="plane-stress")
    for key, bad in [("E", 0.0), ("E", -1.0), ("E", float("nan")), ("radius", 0.0)]:
        args = dict(E=1e7, nu=0.1, radius=0.1, contact_density=30.0, dim=3)
        with pytest.raises(OutOfRangeError, match=key):
            mod.invert(**dict(args, **{key: bad}))
    with pytest.raises(HomogError, match="kn"):
        mod.lame("abc", 1.0, 0.1, 1.0, 2)
    assert issubclass(OutOfRangeError, ValueError)


def test_ks_zero_allowed_kinematic_not_static():
    E, nu = kinematic.elastic(1e8, 0.0, 0.1, 30.0, 3)
    assert nu == pytest.approx(0.25)
    with pytest.raises(OutOfRangeError, match="ks"):
        static.elastic(1e8, 0.0, 0.1, 30.0, 3)


def test_plane_strain_needs_ratio_below_5():
    kinematic.elastic(1e8, 4.9e8, 0.1, 30.0, 2, "plane-strain")
    with pytest.raises(OutOfRangeError, match="ks/kn"):
        kinematic.elastic(1e8, 5e8, 0.1, 30.0, 2, "plane-strain")


def test_array_inputs_broadcast():
    nu = np.array([0.0, 0.1, 0.2])
    kn, ks = kinematic.invert(1e7, nu, 0.25, 24.0, 3)
    assert kn.shape == (3,) and np.all(np.diff(ks) < 0)
    with pytest.raises(OutOfRangeError, match="nu = 0.3"):
        kinematic.invert(1e7, np.array([0.1, 0.3]), 0.25, 24.0, 3)
