"""The Python API (calib/api.py): the same tests as a calibration, exceptions instead of NaN,
fallbacks on the warnings, and the GrainLearning callback's side of the contract."""

from types import SimpleNamespace

import numpy as np
import pytest

import calib
from calib import api
from calib.errors import CalibError
from simulators.errors import RunError, SetupError
from simulators.io import write_npz


@pytest.fixture(scope="module")
def pfile(packing2d, tmp_path_factory):
    f = tmp_path_factory.mktemp("api") / "p.npz"
    write_npz(packing2d, f)
    return str(f)


def test_evaluate_measures_what_the_calibration_measured(pfile, tmp_path):
    kw = dict(simulator="linear", packing=pfile, E=5e7, nu=0.25, convention="intrinsic", strain=2e-4)
    res = api.calibrate(out=tmp_path / "run", **kw)
    assert res.success and (tmp_path / "run" / "result.json").exists()
    for h in res.history:
        r = api.evaluate(pfile, h.kn, h.ks, "linear", convention="intrinsic", strain=2e-4)
        assert (r.E, r.nu, r.nu_direct) == (h.E, h.nu, h.nu_direct)  # bit for bit: one TestParams builder
    assert r.convention == "intrinsic" and r.dim == 2 and r.engine == "linear" and r.as_dict()["E"] == r.E
    again = api.calibrate(out=tmp_path / "run", **kw)  # resumes: nothing re-run
    assert again.x == res.x and again.nfev == res.nfev
    assert calib.api is api and calib.grainlearning_callback is api.grainlearning_callback
    assert calib.settings_for(case="paper-1").n == 1833


def test_failures_are_exceptions_never_nan(pfile, packing2d):
    # Ks = Kn / 100 at a tenth of the compaction stiffness: the slopes admit no real nu (was nu = NaN)
    with pytest.raises(RunError, match="no real nu"):
        api.evaluate(pfile, 1e7, 1e5, "linear")
    with pytest.raises(RunError):
        api.evaluate(packing2d, 1e8, 1e5, "linear")  # not jammed at that Ks
    with pytest.raises((SetupError, CalibError)):
        api.evaluate(pfile, 1e8, 5e7, "no-such-engine")
    with pytest.raises((SetupError, CalibError)):
        api.evaluate(pfile, 1e8, 5e7, "linear", no_such_setting=1)
    with pytest.raises(CalibError):
        api.calibrate(simulator="linear", packing=pfile, E=-1.0)


def test_fallbacks_are_on_the_warnings(pfile):
    """At twice the compaction stiffness the linear engine finds no equilibrium near the 200-disc
    packing and falls back to its own forces: every such evaluation is on the result's warnings."""
    res = api.calibrate(simulator="linear", packing=pfile, E=1e8, nu=0.2, max_evals=2)
    w = {x["code"]: x for x in res.warnings}
    assert "reequilibration_failed" in w and w["reequilibration_failed"]["value"] >= 1
    r = api.evaluate(pfile, res.x["kn"], res.x["ks"], "linear")
    assert "reequilibration_failed" in [x["code"] for x in r.warnings]


def test_grainlearning_callback_fills_the_systems_sim_data(pfile):
    """GrainLearning 2.x calls callback(calibration) and reads calibration.system.set_sim_data(list of
    (observables, steps) arrays), one per row of calibration.system.param_data."""
    cb = api.grainlearning_callback(pfile, E=5e7, nu=0.2, simulator="linear")
    got = []
    system = SimpleNamespace(param_data=np.array([[1e8, 5e7], [1e8, 3e7]]), ctrl_data=np.array([0.0]),
                             set_sim_data=got.append)
    cb(SimpleNamespace(system=system))
    data = got[0]
    assert len(data) == 2 and all(d.shape == (2, 1) for d in data)
    r = api.evaluate(pfile, 1e8, 3e7, "linear")
    assert data[1][0, 0] == r.E / 5e7 and data[1][1, 0] == r.nu / 0.2
    assert [x.ks for x in cb.responses] == [5e7, 3e7]
    bad = SimpleNamespace(system=SimpleNamespace(param_data=np.array([[1e7, 1e5]]), set_sim_data=got.append))
    with pytest.raises(RunError):
        cb(bad)
    lenient = api.grainlearning_callback(pfile, E=5e7, nu=0.2, simulator="linear",
                                         on_failure=lambda kn, ks, exc: (1e3, 1e3))
    lenient(bad)
    assert got[-1][0].tolist() == [[1e3], [1e3]]
