"""Warnings where the physics is odd: each fires on a case built for it and not on a clean one."""

import pytest

from simulators.contacts import packing_stats
from simulators.diagnostics import (SLIDING_LIMIT, elastic_warnings, loading_warnings, packing_warnings,
                                    relative_overlap, sliding_contacts)
from simulators.measure import measure_elastic
from simulators.packing import Material
from simulators.registry import get_simulator
from simulators.spec import PackingSpec, RadiusSpec, TestParams


def _codes(ws):
    return [w.code for w in ws]


@pytest.fixture(scope="module")
def soft_packing():
    """100 discs compacted to 1 MPa at Kn = 5e6 N/m: E about five times the stress, porosity -0.18.

    (At Kn = 1e7 the porosity is about 0, -0.012 to +0.011 over seeds 1-5, so whether it was
    negative depended on the seed: -0.0064 at seed 3, measured on AMD EPYC.)"""
    spec = PackingSpec(dim=2, n=100, radius=RadiusSpec("mono", 0.1), seed=3,
                       material=Material(kn=5e6, ks=2.5e6, friction=0.1))
    return get_simulator("numba").make_packing(spec)


def test_clean_packing_has_no_warning(packing2d):
    assert packing_warnings(packing_stats(packing2d), 2) == []


def test_negative_porosity_says_why(soft_packing):
    st = packing_stats(soft_packing)
    assert st.porosity < 0
    res = measure_elastic(get_simulator("linear"), soft_packing, TestParams(kn=5e6, ks=2.5e6, strain=1e-4))
    ws = elastic_warnings(res, friction=1.0, kn=5e6)
    assert _codes(ws) == ["negative_porosity"]
    w = ws[0]
    assert w.value == pytest.approx(st.porosity) and w.limit == 0.0
    overlap = relative_overlap(res.constant.contacts, 5e6)
    assert 0.02 < overlap < 0.2  # per cent of the contact diameter, not the 0.1-1% of a stiff packing
    assert f"{100 * overlap:.2g}% of the contact diameter" in w.message
    assert f"E is only {res.E / 1e6:.3g} times the confining stress" in w.message


def test_unjammed_packing_and_rattlers(packing2d):
    loose = packing2d.replace(radii=0.98 * packing2d.radii)  # 2% smaller discs: most contacts open
    st = packing_stats(loose)
    ws = packing_warnings(st, 2)
    assert _codes(ws) == ["not_jammed", "rattlers"]
    z = 2 * st.n_contacts / (st.n_particles - st.n_rattlers)
    assert ws[0].value == pytest.approx(z) and z < 3 and ws[0].limit == 3
    assert ws[1].value == pytest.approx(st.n_rattlers / st.n_particles) and ws[1].value > 0.15


def test_sliding_reported_by_the_engine(packing2d):
    lin = get_simulator("linear")
    slip = measure_elastic(lin, packing2d, TestParams(kn=1e8, ks=5e7, friction=0.05, strain=1e-3))
    n = slip.constant.extra["sliding_at_strain"]
    ws = loading_warnings(slip.constant)
    assert _codes(ws) == ["sliding"] and ws[0].test == "constant_stress"
    assert ws[0].value == pytest.approx(n / slip.stats.n_contacts) and ws[0].value > SLIDING_LIMIT
    assert "at the peak strain" in ws[0].message
    clean = measure_elastic(lin, packing2d, TestParams(kn=1e8, ks=5e7, friction=1.0, strain=1e-4))
    assert elastic_warnings(clean, friction=1.0) == []


def test_numba_low_friction_slides_and_does_not_return(packing2d):
    nb = get_simulator("numba")
    res = measure_elastic(nb, packing2d, TestParams(kn=1e8, ks=5e7, friction=0.1, strain=5e-4, unload=True))
    # compacted at friction 0.1 and tested at 0.1: contacts sit at the Coulomb limit from the start
    n0 = sliding_contacts(res.constant.contacts, 0.1)
    # measured 16 of 366 (4.4%, AMD EPYC): a bound at SLIDING_LIMIT (3%) sat on it; the warning
    # itself comes from the count at the peak strain (56 of 366 measured), asserted below
    assert n0 / res.stats.n_contacts > 0.01
    ws = loading_warnings(res.constant, friction=0.1)
    assert "sliding" in _codes(ws) and "not_returned" in _codes(ws)
    back = next(w for w in ws if w.code == "not_returned")
    assert res.constant.returned is False
    assert back.value == pytest.approx(res.constant.slope_unload / res.constant.slope - 1) and abs(back.value) > 0.01
    # loaded twice as slowly as by default: unloading then returns to 0.03% / 0.02% (measured, AMD
    # EPYC); at the default rate the branches ring, 0.65% at strain 1e-4 (1.1% at 5e-5), on the 1%
    # of `returned`
    clean = measure_elastic(nb, packing2d, TestParams(kn=1e8, ks=5e7, friction=1.0, strain=1e-4, unload=True,
                                                      options={"load_time": 80.0}))
    assert clean.constant.returned and clean.fixed.returned
    assert elastic_warnings(clean, friction=1.0, kn=1e8) == []


def test_a_specimen_without_contacts_has_none_sliding():
    """A packing that fell apart (no contact left) counts 0 sliding contacts, in 2D and 3D."""
    import numpy as np

    from simulators.contacts import ContactList
    from simulators.diagnostics import sliding_contacts

    for dim in (2, 3):
        empty = ContactList(i=np.zeros(0, np.int64), j=np.zeros(0, np.int64), branch=np.zeros((0, dim)),
                            normal_force=np.zeros(0), shear_force=np.zeros((0, dim)))
        assert sliding_contacts(empty, 0.5) == 0
    one = ContactList(i=np.array([0]), j=np.array([1]), branch=np.array([[1.0, 0.0]]), normal_force=np.array([2.0]),
                      shear_force=np.array([[0.0, 1.0]]))
    assert sliding_contacts(one, 0.5) == 1 and sliding_contacts(one, 0.6) == 0  # |Fs| = 1 against mu Fn
