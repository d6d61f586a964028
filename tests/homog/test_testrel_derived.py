"""The test relations Eqs. 24-27 (homog.testrel) against the sympy derivation of the two slopes."""

import pytest
import sympy as sp

from homog import derivation as D
from homog import kinematic, static
from homog._symbols import Kn, Ks, r, rho
from homog.testrel import elastic_from_slopes, slopes_from_elastic

CASES = [(s, 2, cv) for s in D.SOLUTIONS for cv in ("paper", "intrinsic", "plane-strain")] + \
        [(s, 3, "3d") for s in D.SOLUTIONS]
POINTS = [(1e8, 2e7), (1e8, 7e7), (3e7, 3e6)]


@pytest.mark.parametrize("solution,dim,conv", CASES)
def test_slopes_of_the_homogenised_solid(solution, dim, conv):
    """Constant-confinement and fixed-lateral slopes (derived) <-> E, nu (numpy testrel)."""
    mod = {"kinematic": kinematic, "static": static}[solution]
    sc, sf = D.slopes(solution, dim)
    for kn, ks in POINTS:
        vals = {Kn: kn, Ks: ks, r: 0.1, rho: 40.0}
        sc_v, sf_v = float(sc.subs(vals)), float(sf.subs(vals))
        E, nu = mod.elastic(kn, ks, 0.1, 40.0, dim, conv)
        assert slopes_from_elastic(E, nu, dim, conv) == pytest.approx((sc_v, sf_v), rel=1e-10)
        assert elastic_from_slopes(sc_v, sf_v, dim, conv) == pytest.approx((E, nu), rel=1e-9)


def test_fixed_lateral_slope_is_lambda_plus_2mu():
    for dim in (2, 3):
        lam, mu = D.kinematic_lame(dim)
        assert sp.simplify(D.slopes("kinematic", dim)[1] - (lam + 2 * mu)) == 0
