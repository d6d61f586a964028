"""Calibration warnings: a first guess clipped to the kinematic range, negative porosity, odd tests."""

import json

import pytest

from calib.calibrate import run_calibration
from calib.diagnostics import calibration_warnings, guess_warnings
from calib.guess import first_guess
from calib.problem import Target
from calib.settings import PRESETS, Settings
from simulators.io import write_npz
from simulators.packing import Material
from simulators.registry import get_simulator
from simulators.spec import PackingSpec, RadiusSpec


def test_guess_clipped_only_outside_the_kinematic_range():
    t = Target(E=1e7, nu=0.3, dim=3)  # Eq. 30 gives Ks < 0 above nu = 1/4
    g = first_guess(t, 0.25, 24.0)
    ws = guess_warnings(g, t)
    assert [w.code for w in ws] == ["guess_clipped"] and ws[0].limit == pytest.approx(g["nu_used"])
    assert g["nu_used"] < 0.25 and ws[0].value == 0.3
    ok = Target(E=1e7, nu=0.2, dim=3)
    assert guess_warnings(first_guess(ok, 0.25, 24.0), ok) == []


def _calibrate(packing, tmp_path, E):
    f = tmp_path / "p.npz"
    write_npz(packing, f)
    s = Settings(**{**PRESETS["default"], "simulator": "linear", "packing": str(f), "E": E, "nu": 0.15,
                    "convention": "intrinsic", "max_evals": 6})
    res, last = run_calibration(s, get_simulator("linear"))
    return s, res, last


def test_soft_calibration_warns_of_negative_porosity(tmp_path):
    spec = PackingSpec(dim=2, n=100, radius=RadiusSpec("mono", 0.1), seed=3,
                       material=Material(kn=1e7, ks=5e6, friction=0.1))
    soft = get_simulator("numba").make_packing(spec)
    s, res, last = _calibrate(soft, tmp_path, 1e7)
    ws = calibration_warnings(res, last, target=Target(E=1e7, nu=0.15, convention="intrinsic"),
                              friction=s.friction)
    codes = [w["code"] for w in ws]
    assert codes.count("negative_porosity") == 1
    w = ws[codes.index("negative_porosity")]
    assert w["value"] == pytest.approx(min(h.porosity for h in res.history)) and w["value"] < 0
    assert "times the confining stress" in w["message"]
    json.dumps(ws)  # JSON-ready as it is


def test_clean_calibration_has_no_warning(packing2d, tmp_path):
    s, res, last = _calibrate(packing2d, tmp_path, 2e7)
    assert res.success
    # the confining stress as the calibration passes it (s.stress): 2e7 is exactly 20 x 1 MPa, the
    # range's edge, where a stress read off the curve (1 MPa + rounding) would tip it over
    assert calibration_warnings(res, last, target=Target(E=2e7, nu=0.15, convention="intrinsic"),
                                friction=s.friction, stress=s.stress) == []
