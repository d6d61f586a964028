"""The sympy derivation: closed forms checked against hand derivations, the printed 3D forms,
and the shipped numpy formulas at random points."""

from functools import lru_cache

import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from homog import derivation as D
from homog import kinematic, static
from homog._symbols import E, Kn, Ks, nu, r, rho

c = rho * r**2
MODULES = {"kinematic": kinematic, "static": static}
CASES = [(s, 2, cv) for s in D.SOLUTIONS for cv in ("paper", "intrinsic", "plane-strain")] + \
        [(s, 3, "3d") for s in D.SOLUTIONS]


def _eq(a, b):
    return sp.simplify(a - b) == 0


def test_kinematic_2d_lame_by_hand():
    # by hand: <xi_i xi_j xi_m xi_n> = (d_ij d_mn + d_im d_jn + d_in d_jm)/8 and <xi_j xi_n> = d_jn/2
    # on the circle; with L^2 = 4r^2: lam = 4c (Kn - Ks)/8, mu = 4c [(Kn - Ks)/8 + Ks/4]
    lam, mu = D.kinematic_lame(2)
    assert _eq(lam, c * (Kn - Ks) / 2)
    assert _eq(mu, c * (Kn + Ks) / 2)


def test_kinematic_3d_lame_equals_printed_eq21():
    # the printed 3D Eq. 21: 2c(2Kn + 3Ks)/15 (d_in d_jm + d_im d_jn) + 4c(Kn - Ks)/15 d_ij d_mn
    lam, mu = D.kinematic_lame(3)
    assert _eq(lam, 4 * c * (Kn - Ks) / 15)
    assert _eq(mu, 2 * c * (2 * Kn + 3 * Ks) / 15)


def test_kinematic_3d_elastic_equals_printed_eqs22_23_30():
    Ed, nud = D.elastic("kinematic", 3)
    assert _eq(Ed, 4 * c * Kn / 3 * (2 * Kn + 3 * Ks) / (4 * Kn + Ks))
    assert _eq(nud, (Kn - Ks) / (4 * Kn + Ks))
    kn, ks = D.inverse("kinematic", 3)
    assert _eq(kn, 3 * E / (4 * c * (1 - 2 * nu)))
    assert _eq(ks, 3 * E * (1 - 4 * nu) / (4 * c * (1 - nu - 2 * nu**2)))


def test_static_same_bulk_and_lower_shear_than_kinematic():
    for dim in (2, 3):
        lk, mk = D.kinematic_lame(dim)
        ls, ms = D.static_lame(dim)
        assert _eq(lk + 2 * mk / dim, ls + 2 * ms / dim)       # bulk modulus
    # 2D: mu_k - mu_s = c (Kn - Ks)^2 / (2 (Kn + Ks)) >= 0 (arithmetic vs harmonic mean)
    assert _eq(D.kinematic_lame(2)[1] - D.static_lame(2)[1], c * (Kn - Ks)**2 / (2 * (Kn + Ks)))


def test_static_equals_kinematic_when_ks_equals_kn():
    for dim in (2, 3):
        for a, b in zip(D.kinematic_lame(dim), D.static_lame(dim)):
            assert _eq(a.subs(Ks, Kn), b.subs(Ks, Kn))


def test_eq27_root_solves_eq25_over_eq24():
    n = sp.Symbol("n", positive=True)
    x = D.eq27_derived()
    for nv in (1, sp.Rational(11, 10), 2, 5):
        xv = x.subs(n, nv)
        assert sp.simplify((1 - xv) / ((1 + xv) * (1 - 2 * xv)) - nv) == 0
        assert 0 <= float(xv) < 0.5


def test_paper_reading_of_nu2():
    # nu2 = nu sqrt(2/(1-nu)) and its inverse nu = nu2 (sqrt(nu2^2 + 8) - nu2)/4 (nu2 >= 0)
    for v in (sp.Rational(1, 10), sp.Rational(1, 5), sp.Rational(2, 5)):
        nu2 = D.paper_nu2().subs(nu, v)
        assert sp.simplify(D.paper_nu_of_nu2().subs(nu, nu2) - v) == 0


@lru_cache(maxsize=None)
def _lambdified(solution, dim, conv):
    Ef, nuf = D.elastic(solution, dim, conv)
    knf, ksf = D.inverse(solution, dim, conv)
    # evaluated in 40-digit mpmath: Eq. 27 near n = 1 cancels badly in double precision
    fw = sp.lambdify((Kn, Ks, r, rho), (Ef, nuf), "mpmath")
    inv = sp.lambdify((E, nu, r, rho), (knf, ksf), "mpmath")

    def hp(f):
        def call(*args):
            with mpmath.workdps(40):
                return f(*(mpmath.mpf(a) for a in args))
        return call

    return hp(fw), hp(inv)


@pytest.mark.parametrize("solution,dim,conv", CASES)
@settings(max_examples=15, deadline=None, derandomize=True)
@given(kn=st.floats(1e5, 1e10), ratio=st.floats(0.01, 1.0), radius=st.floats(1e-3, 1.0),
       dens=st.floats(0.1, 1e4), frac=st.floats(0.01, 0.99))
def test_numpy_equals_sympy(solution, dim, conv, kn, ratio, radius, dens, frac):
    mod = MODULES[solution]
    fw, inv = _lambdified(solution, dim, conv)
    E_np, nu_np = mod.elastic(kn, ratio * kn, radius, dens, dim, conv)
    E_sp, nu_sp = fw(kn, ratio * kn, radius, dens)
    assert E_np == pytest.approx(float(E_sp), rel=1e-10)
    assert nu_np == pytest.approx(float(nu_sp), rel=1e-9, abs=1e-12)
    lo, hi = mod.nu_range(dim, conv)
    target_nu = lo + frac * (hi - lo)
    kn_np, ks_np = mod.invert(1e7, target_nu, radius, dens, dim, conv)
    kn_sp, ks_sp = inv(1e7, target_nu, radius, dens)
    assert kn_np == pytest.approx(float(kn_sp), rel=1e-9)
    assert ks_np == pytest.approx(float(ks_sp), rel=1e-8, abs=1e-9 * kn_np)


@pytest.mark.parametrize("solution,dim,conv", CASES)
def test_nu_range_is_the_image_of_ks_in_0_inf(solution, dim, conv):
    """The derived nu at Ks -> 0 and Ks -> inf (Ks = Kn for 'paper', the nu2 >= 0 branch) bound nu_range."""
    k = sp.Symbol("k", positive=True)
    _, nuf = D.elastic(solution, dim, conv)
    nuk = sp.simplify(nuf.subs(Ks, k * Kn))
    at0 = float(sp.limit(nuk, k, 0, "+"))
    far = float(nuk.subs(k, 1)) if conv == "paper" else float(sp.limit(nuk, k, sp.oo))
    lo, hi = MODULES[solution].nu_range(dim, conv)
    if conv == "plane-strain" and solution == "kinematic":
        far = -1.0           # no 3D solid below nu = -1 (reached at Ks/Kn = 5)
        assert float(nuk.subs(k, 5)) == pytest.approx(-1.0)
    assert (lo, hi) == pytest.approx((min(at0, far), max(at0, far)))


def test_direction_average_is_normalised():
    for dim in (2, 3):
        assert D.direction_average(sp.Integer(1), dim) == 1
        xi = D.direction_symbols(dim)
        assert D.direction_average(sum(x**2 for x in xi), dim) == 1
        assert D.direction_average(xi[0]**2, dim) == sp.Rational(1, dim)
    assert D.direction_average(D.direction_symbols(3)[0]**4, 3) == sp.Rational(1, 5)   # <cos^4> on the sphere
    assert D.direction_average(D.direction_symbols(2)[0]**4, 2) == sp.Rational(3, 8)   # <cos^4> on the circle


def test_eq34_from_eqs31_33():
    phi, Ncbar = sp.symbols("phi Nbar_c", positive=True)
    assert _eq(D.area_per_contact(2), 2 * sp.pi * r**2 / ((1 - phi) * Ncbar))
    assert _eq(D.area_per_contact(3), 8 * sp.pi * r**3 / (3 * (1 - phi) * Ncbar))


def test_numpy_modules_do_not_import_sympy():
    import subprocess
    import sys

    code = ("import sys; import homog, homog.kinematic, homog.static, homog.generalised, homog.packing_rel; "
            "print('sympy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_vectorised_over_arrays():
    kn = np.array([1e8, 2e8, 3e8])
    ks = np.array([1e7, 5e7, 3e8])
    E_v, nu_v = kinematic.elastic(kn, ks, 0.1, 40.0, 2, "intrinsic")
    for i in range(3):
        e, v = kinematic.elastic(kn[i], ks[i], 0.1, 40.0, 2, "intrinsic")
        assert E_v[i] == e and nu_v[i] == v
