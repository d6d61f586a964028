"""The paper's analytical first guesses (iteration 0 of Tables 3 and 6) from the derived formulas.

Numbers copied from Qu et al. (2019):
* Table 3 (case 1, 2D monodisperse, r = 0.1 m, target E = 1e7 Pa, nu = 0.2), row 0:
  Kn0 = 13352500 N/m, Ks0 = 4450833 N/m.
* Table 6 (case 4, 3D monodisperse, r = 0.25 m, target E = 1e7 Pa, nu = 0.2), row 0:
  Kn0 = 8342918 N/m, Ks0 = 1390486 N/m.

The ratio Ks0/Kn0 does not depend on the packing estimate, so it identifies the formula:
1/3 in 2D is the derived kinematic inverse in the ``intrinsic`` convention, (1 - 3 nu)/(1 + nu);
1/6 in 3D is Eq. 30, (1 - 4 nu)/(1 + nu). Kn0 then fixes the packing estimate they used:
S/(Nc r^2) = 2 pi P with P = 1/((1 - phi) Nbar_c) = 0.34002 (2D), and
V/(Nc r^2) = 8 pi r P / 3 with P = 0.31867 (3D, r = 0.25 m).
"""

import math

import pytest

from homog import kinematic, packing_rel, static
from homog.printed import eq29_30

KN0_2D, KS0_2D = 13352500.0, 4450833.0     # Table 3, row 0
KN0_3D, KS0_3D = 8342918.0, 1390486.0      # Table 6, row 0


def test_table3_ratio_is_derived_kinematic_intrinsic():
    rho = 100.0   # any packing: the ratio does not depend on it
    kn, ks = kinematic.invert(1e7, 0.2, 0.1, rho, 2, "intrinsic")
    assert ks / kn == pytest.approx(KS0_2D / KN0_2D, rel=1e-6)
    assert ks / kn == pytest.approx(1 / 3)
    # no other reading gives 1/3: paper 0.039, plane-strain 0.2, static intrinsic 0.5
    for mod, conv in [(kinematic, "paper"), (kinematic, "plane-strain"), (static, "intrinsic"),
                      (static, "paper"), (static, "plane-strain")]:
        kn, ks = mod.invert(1e7, 0.2, 0.1, rho, 2, conv)
        assert abs(ks / kn - 1 / 3) > 0.01, (mod.__name__, conv)


def test_printed_eq29_gives_negative_ks_at_nu_0_2():
    import sympy as sp

    from homog._symbols import E, nu, r, rho

    _, ks = eq29_30(2)
    assert float(ks.subs({E: 1e7, nu: sp.Rational(1, 5), r: sp.Rational(1, 10), rho: 50})) < 0


def test_table3_row0_reproduced():
    P = 0.34002
    rho = packing_rel.contact_density_from_parameter(0.1, P, 2)
    assert 1.0 / (rho * 0.1**2) == pytest.approx(2 * math.pi * P)        # S/(Nc r^2)
    kn, ks = kinematic.invert(1e7, 0.2, 0.1, rho, 2, "intrinsic")
    assert kn == pytest.approx(KN0_2D, rel=2e-5)
    assert ks == pytest.approx(KS0_2D, rel=2e-5)


def test_table6_row0_reproduced():
    P = 0.31867
    rho = packing_rel.contact_density_from_parameter(0.25, P, 3)
    kn, ks = kinematic.invert(1e7, 0.2, 0.25, rho, 3)
    assert kn == pytest.approx(KN0_3D, rel=2e-5)
    assert ks == pytest.approx(KS0_3D, rel=2e-5)
    assert ks / kn == pytest.approx(1 / 6)
    # the printed Eq. 30 agrees (3D is printed correctly)
    import sympy as sp

    from homog._symbols import E, nu, r
    from homog._symbols import rho as rho_s

    kn_p, ks_p = eq29_30(3)
    vals = {E: 10**7, nu: sp.Rational(1, 5), r: sp.Rational(1, 4), rho_s: rho}
    assert float(kn_p.subs(vals)) == pytest.approx(kn, rel=1e-12)
    assert float(ks_p.subs(vals)) == pytest.approx(ks, rel=1e-12)
