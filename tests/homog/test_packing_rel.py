"""Packing relations, Eqs. 31-34."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from homog import derivation as D
from homog import packing_rel as P
from homog._symbols import Ncbar, phi, r
from homog.errors import OutOfRangeError


def test_eqs_31_32_by_hand():
    assert P.coordination(300, 150) == 4.0           # 2 Nc / Np
    assert P.porosity(0.8, 1.0) == pytest.approx(0.2)
    assert P.packing_parameter(0.2, 4.0) == pytest.approx(1 / 3.2)


def test_square_lattice_contact_density():
    # square lattice of discs: phi = 1 - pi/4, Nbar_c = 4, one cell 4 r^2 with 2 contacts
    r0 = 0.1
    rho = P.contact_density(r0, 1 - math.pi / 4, 4.0, 2)
    assert rho == pytest.approx(2 / (4 * r0**2))
    # simple cubic spheres: phi = 1 - pi/6, Nbar_c = 6, one cell 8 r^3 with 3 contacts
    assert P.contact_density(r0, 1 - math.pi / 6, 6.0, 3) == pytest.approx(3 / (8 * r0**3))


@pytest.mark.parametrize("dim", [2, 3])
@settings(max_examples=20, deadline=None, derandomize=True)
@given(radius=st.floats(1e-3, 1.0), por=st.floats(0.0, 0.9), z=st.floats(1.0, 12.0))
def test_per_contact_equals_derived_eq34(dim, radius, por, z):
    derived = float(D.area_per_contact(dim).subs({r: radius, phi: por, Ncbar: z}))
    assert P.per_contact(radius, por, z, dim) == pytest.approx(derived, rel=1e-12)


def test_rejections():
    for kw, match in [(dict(radius=0.0, porosity=0.2, coordination=4, dim=2), "radius"),
                      (dict(radius=0.1, porosity=1.0, coordination=4, dim=2), "porosity"),
                      (dict(radius=0.1, porosity=-0.1, coordination=4, dim=2), "porosity"),
                      (dict(radius=0.1, porosity=0.2, coordination=0, dim=2), "coordination"),
                      (dict(radius=0.1, porosity=float("nan"), coordination=4, dim=2), "porosity"),
                      (dict(radius=0.1, porosity=0.2, coordination=4, dim=1), "dim")]:
        with pytest.raises(OutOfRangeError, match=match):
            P.contact_density(**kw)
    with pytest.raises(OutOfRangeError, match="n_particles"):
        P.coordination(10, 0)
    with pytest.raises(OutOfRangeError, match="solid/total"):
        P.porosity(2.0, 1.0)
