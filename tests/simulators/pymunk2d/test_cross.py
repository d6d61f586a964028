"""Cross-validation: the numba and pymunk engines share no force or integration code, so on the
same saved packing with the same Kn, Ks and loading they must give the same E and nu (issue 4).

A 300-disc packing is compacted once (numba engine, 1 MPa, initial friction 0.1), saved, loaded,
and tested by both engines at the same explicit strain rate, Ks/Kn = 0.5. Tolerance 3% on E,
on nu from the two slopes (Eq. 27) and on nu from the lateral strain.
"""

import pytest

from simulators.measure import measure_elastic
from simulators.io import load_packing, write_npz
from simulators.packing import Material
from simulators.registry import get_simulator
from simulators.spec import PackingSpec, RadiusSpec, TestParams

dem = pytest.importorskip("simulators.dem.simulator", reason="the numba engine is not installed")

PARAMS = TestParams(kn=1e8, ks=5e7, friction=1.0, strain=5e-4, strain_rate=2e-4)


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    spec = PackingSpec(n=300, radius=RadiusSpec("mono", 0.1), seed=5,
                       material=Material(kn=1e8, ks=5e7, friction=0.1))
    path = tmp_path_factory.mktemp("cross") / "p300.npz"
    write_npz(get_simulator("numba").make_packing(spec), path)
    return path


def test_numba_and_pymunk_agree_on_one_saved_packing(saved):
    packing = load_packing(saved)
    a = measure_elastic(get_simulator("numba"), packing, PARAMS)
    b = measure_elastic(get_simulator("pymunk"), load_packing(saved), PARAMS)
    assert a.constant.engine == "numba" and b.constant.engine == "pymunk"
    assert b.E == pytest.approx(a.E, rel=0.03)
    assert b.nu == pytest.approx(a.nu, rel=0.03)
    assert b.nu_direct == pytest.approx(a.nu_direct, rel=0.03)
    # the same packing statistics at the start of loading
    assert b.stats.n_contacts == pytest.approx(a.stats.n_contacts, rel=0.02)
    assert b.stats.porosity == pytest.approx(a.stats.porosity, abs=1e-3)
