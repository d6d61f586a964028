"""One contract test over every registered simulator (the plugin layer's promise).

Each simulator declares what it supports; each supported (dim, test) is run on the same small
compacted packing and must return a complete, consistent TestResult; unsupported requests fail
with UnsupportedError before any work.
"""

import math

import numpy as np
import pytest

from simulators.contacts import packing_stats
from simulators.errors import UnsupportedError
from simulators.registry import default_registry
from simulators.spec import TESTS, TestParams

NAMES = default_registry().names()


def test_builtin_engines_are_registered():
    assert {"numba", "linear"} <= set(NAMES), NAMES


@pytest.mark.parametrize("name", NAMES)
def test_declaration(name):
    sim = default_registry().get(name)
    d = sim.describe()
    assert d["name"] == name and d["version"]
    assert set(d["dims"]) <= {2, 3} and d["dims"]
    assert set(d["tests"]) <= set(TESTS) and d["tests"]


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("dim", [2, 3])
def test_runs_every_declared_test(name, dim, packing2d, packing3d):
    sim = default_registry().get(name)
    packing = packing2d if dim == 2 else packing3d
    params = TestParams(kn=1e8, ks=5e7, strain=2e-4)
    if dim not in sim.dims:
        with pytest.raises(UnsupportedError):
            sim.check_dim(dim)
        return
    ref = packing_stats(packing)
    for test in sim.tests:
        r = sim.run_test(packing, test, params)
        assert r.test == test and r.dim == dim and r.engine == name
        T = r.axial_strain.shape[0]
        assert T >= 2 and r.axial_stress.shape == (T,) and r.lateral_strain.shape == (T,)
        assert 2 <= r.n_loading <= T
        assert math.isfinite(r.slope) and r.slope > 0
        # the slope is that of the recorded loading branch
        x, y = r.axial_strain[: r.n_loading], r.axial_stress[: r.n_loading]
        assert r.slope == pytest.approx(np.polyfit(x, y, 1)[0], rel=1e-6)
        assert r.axial_strain[r.n_loading - 1] == pytest.approx(params.strain, rel=0.05)
        # statistics describe the tested packing (re-equilibration moves it only slightly)
        assert r.stats.n_particles == packing.n
        assert abs(r.stats.porosity - ref.porosity) < 0.01
        assert r.contacts.branch.shape == (r.contacts.n, dim)
    for t in set(TESTS) - set(sim.tests):
        with pytest.raises(UnsupportedError):
            sim.check_test(t)
