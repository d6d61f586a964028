"""Sensitivities dKn/dE, dKn/dnu, dKs/dE, dKs/dnu against finite differences of calibrations.

The case: 200 discs compacted to 1 MPa at Kn = 1e8 N/m, calibrated with the linear engine to
E = 100 MPa, nu = 0.2 at fixed geometry (``reequilibrate = false``: the packing's own forces, so
E*, nu* are smooth in Kn, Ks). Re-equilibrated responses are rough at the per-cent scale
(contacts open and close as the overlaps change), which no local slope follows; docs/uncertainty.md
gives the measured figures for the default case.
"""

import dataclasses
import math

import pytest

from calib.calibrate import run_calibration
from calib.evaluate import DemEvaluator
from calib.methods import METHODS
from calib.problem import Target
from calib.sensitivity import propagate, sensitivity
from calib.settings import Settings
from calib.twostage import two_stage
from simulators.io import write_npz
from simulators.registry import get_simulator

H = 0.01
KEYS = ("dKn_dE", "dKs_dE", "dKn_dnu", "dKs_dnu")


@pytest.fixture(scope="module")
def case(packing2d, tmp_path_factory):
    f = tmp_path_factory.mktemp("sens") / "p.npz"
    write_npz(packing2d, f)
    base = dict(simulator="linear", packing=str(f), E=1e8, nu=0.2, stress=1e6, tol=1e-8, max_evals=30,
                guess_convention="intrinsic", options={"reequilibrate": False})
    sim = get_simulator("linear")

    def cal(probe=False, **kw):
        res, _ = run_calibration(Settings(**{**base, **kw}), sim, probe=probe)
        assert res.success, res.message
        return res

    cal.base = base

    r0, rE, rn = cal(), cal(E=1e8 * (1 + H)), cal(nu=0.2 * (1 + H))
    fd = {"dKn_dE": (rE.x["kn"] - r0.x["kn"]) / (1e8 * H), "dKs_dE": (rE.x["ks"] - r0.x["ks"]) / (1e8 * H),
          "dKn_dnu": (rn.x["kn"] - r0.x["kn"]) / (0.2 * H), "dKs_dnu": (rn.x["ks"] - r0.x["ks"]) / (0.2 * H)}
    return cal, r0, fd


def test_probed_sensitivities_agree_with_finite_differences_of_two_calibrations(case):
    cal, r0, fd = case
    rp = cal(probe=True)
    assert rp.x == r0.x and rp.nfev == r0.nfev  # the probe changes nothing but the Jacobian
    s = rp.sensitivity
    assert s["available"] and not s["coarse"] and "probe" in s["source"]
    for k in KEYS:
        assert s[k] == pytest.approx(fd[k], rel=0.05), k  # measured: within 1.1%


def test_the_methods_own_jacobian_costs_nothing_and_is_close(case):
    """The quasi-Newton matrix: no extra evaluation; measured within 10% here (docs/uncertainty.md).

    Measured (AMD EPYC, the same to 1e-9 with OpenBLAS's SkylakeX and Sandybridge kernels): 2.8%
    (dKn/dE), 7.4% (dKs/dE), 9.7% (dKn/dnu), 8.4% (dKs/dnu); the old 15% sat on the 9.7%, and the
    default case's table (docs/uncertainty.md) agrees within 10-25%, hence 25%.
    """
    _, r0, fd = case
    s = r0.sensitivity
    assert s["available"] and len(r0.history) == r0.nfev
    for k in KEYS:
        assert s[k] == pytest.approx(fd[k], rel=0.25), k
    assert math.copysign(1, s["dKs_dnu"]) == -1  # a larger nu needs a smaller Ks/Kn


def test_propagation_is_linear_in_the_target_errors(case):
    _, r0, _ = case
    s = r0.sensitivity
    a, b = propagate(s, 2e6, 0.0), propagate(s, 4e6, 0.0)
    assert b["kn"]["sd"] == pytest.approx(2 * a["kn"]["sd"]) and a["kn"]["sd"] == pytest.approx(abs(s["dKn_dE"]) * 2e6)
    assert abs(a["correlation"]) == pytest.approx(1.0)  # one source of error: Kn and Ks move together
    lo, hi = a["ks"]["ci95"]
    assert lo < r0.x["ks"] < hi


def test_paper_method_and_E_only_say_what_they_have(case):
    cal = case[0]
    res, _ = run_calibration(Settings(**{**cal.base, "method": "paper", "tol": 1e-2, "max_evals": 3}),
                             get_simulator("linear"))
    assert not res.sensitivity["available"] and "paper" in res.sensitivity["why"]
    s = cal(nu=None, beta1=1.0, beta2=0.0).sensitivity
    assert s["available"] and s["dKn_dnu"] is None
    assert s["elasticity"]["dlnKn_dlnE"] == pytest.approx(s["elasticity"]["dlnKs_dlnE"])  # Ks/Kn fixed


def test_two_stage_result_carries_the_surrogates_jacobian(packing2d):
    """The judge modelled as a x surrogate (E) and surrogate + b (nu): the judge's Jacobian in
    (ln E, nu) is the surrogate's. Judge here: the linear engine's E* x 1.03 and nu* - 0.01."""
    sim = get_simulator("linear")
    from calib.problem import Prepared, make_spec, make_test_params

    s = Settings(simulator="linear", E=1e8, nu=0.2, tol=1e-6, max_evals=4, options={"reequilibrate": False})
    target = Target(E=1e8, nu=0.2)
    test = make_test_params(s)
    sur = DemEvaluator(simulator=sim, target=target, mode="retest", test=test, packing=packing2d)
    inner = DemEvaluator(simulator=sim, target=target, mode="retest", test=test, packing=packing2d)

    def judge(kn, ks):
        ev = inner(kn, ks)
        E, nu = 1.03 * ev.E, ev.nu - 0.01
        eE, en, L = target.errors(E, nu)
        return dataclasses.replace(ev, E=E, nu=nu, E_error=eE, nu_error=en, error=L, engine="judge")

    guess = {"kn": 1.3e8, "ks": 4.4e7, "radius": 0.1, "contact_density": 50.0}
    prep = Prepared(target=target, spec=make_spec(s, 1e8, 5e7), test=test, packing=packing2d, guess=guess)
    res = two_stage(judge, sur, (1.3e8, 4.4e7), s, prep, METHODS["scaled"])
    assert res.success and res.jacobian and "two-stage" in res.jacobian["source"]
    assert res.jacobian["target"] == {"E": 1e8, "nu": 0.2}
    assert sensitivity(res.jacobian, res.x)["available"]
