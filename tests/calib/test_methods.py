"""The calibration methods as algorithms (the DEM end-to-end runs are in test_end_to_end.py).

The paper's update is checked against the paper's own Table 3; the scaling method against a
response that obeys the linear contact model's exact scaling law (E = Kn g(Ks/Kn), nu = h(Ks/Kn)).
"""

import math

import pytest

from calib.descent import paper_descent, paper_step
from calib.problem import Target
from calib.result import Evaluation
from calib.scaled import scaled_solve

# Table 3 (case 1) rows 1-3, as printed: Kn, Ks, E_error, nu_error. Row 0: Kn0 = 13352500, Ks0 = 4450833.
KN0, KS0 = 13352500.0, 4450833.0
ROW1 = (10414950.0, 3471650.0, -0.001, 0.178)
ROW2 = (10414934.0, 3471640.0, 0.049, 0.021)
ROW3 = (10182886.0, 3431141.0)


def test_paper_step_reproduces_table3_row3():
    L = lambda r: 0.5 * r[2] ** 2 + 0.5 * r[3] ** 2  # Eq. 35, beta1 = beta2 = 0.5
    dk = ((ROW2[0] - ROW1[0]) / KN0, (ROW2[1] - ROW1[1]) / KS0)
    step = paper_step(dk, L(ROW1), L(ROW2), (1e-3, 1e-3))
    got = (step[0] * KN0, step[1] * KS0)
    want = (ROW3[0] - ROW2[0], ROW3[1] - ROW2[1])  # -232048, -40499 N/m
    # printed errors have 3 decimals, so the secant carries a few per cent of rounding
    assert got[0] == pytest.approx(want[0], rel=0.03)
    assert got[1] == pytest.approx(want[1], rel=0.03)


def test_first_step_is_minus_alpha_k():
    """Table 6 row 1 = row 0 scaled by (1 - alpha_n, 1 - alpha_s) with alpha = (0.1, -0.5)."""
    seen = []

    def ev(kn, ks):
        seen.append((kn, ks))
        return _ev(len(seen) - 1, kn, ks, 1.0)

    paper_descent(ev, (8342918.0, 1390486.0), alpha=(0.1, -0.5), eta=(1e-2, 1e-2), max_evals=2)
    assert seen[1][0] == pytest.approx(7508626, abs=1)  # Table 6 row 1
    assert seen[1][1] == pytest.approx(2085730, abs=1)


def _ev(i, kn, ks, L, E=1.0, nu=0.2):
    return Evaluation(index=i, kn=kn, ks=ks, E=E, nu=nu, nu_direct=nu, E_error=0.0, nu_error=0.0, error=L)


def _scaling_response(target, g, h):
    """An evaluator obeying E = Kn g(rho), nu = h(rho) exactly (the model's scaling law)."""
    count = []

    def ev(kn, ks):
        E, nu = kn * g(ks / kn), h(ks / kn)
        eE, enu, L = target.errors(E, nu)
        count.append(1)
        return Evaluation(index=len(count) - 1, kn=kn, ks=ks, E=E, nu=nu, nu_direct=nu,
                          E_error=eE, nu_error=enu, error=L)

    return ev


def test_scaled_converges_in_few_evaluations_on_exact_scaling():
    # a response unlike the analytical model (which the method only uses for its shape)
    g = lambda r: 0.9 * (1 + 2 * r) / (3 + r)
    h = lambda r: 0.33 * (1 - r) / (1 + 1.5 * r) + 0.02
    model = lambda kn, ks: (kn * (1 + ks / kn) / (3 + ks / kn), (1 - ks / kn) / (3 + ks / kn))
    t = Target(E=1e7, nu=0.15, dim=2, convention="intrinsic")
    res = scaled_solve(_scaling_response(t, g, h), (1.2e7, 0.3 * 1.2e7), t, model, tol=1e-4, max_evals=8)
    assert res.success, res.message
    assert res.nfev <= 4
    r = res.x["ks"] / res.x["kn"]
    assert h(r) == pytest.approx(0.15, rel=0.015)


def test_scaled_E_only_is_one_rescaling():
    g = lambda r: 0.7 * (1 + r)
    t = Target(E=1e7, nu=None, dim=3, convention="3d", beta1=1.0, beta2=0.0)
    model = lambda kn, ks: (kn * (2 + 3 * ks / kn) / (4 + ks / kn), 0.2)
    res = scaled_solve(_scaling_response(t, g, lambda r: 0.2), (1e7, 2e6), t, model, tol=1e-10, max_evals=5)
    assert res.success and res.nfev == 2
    assert res.x["ks"] / res.x["kn"] == pytest.approx(0.2)  # ratio kept
    assert res.x["kn"] * g(0.2) == pytest.approx(1e7, rel=1e-12)


def test_non_convergence_is_data_with_best_point():
    t = Target(E=1e7, nu=0.2, dim=2, convention="intrinsic")
    calls = []

    def ev(kn, ks):  # E fixed far from the target: cannot converge
        calls.append(1)
        eE, enu, L = t.errors(2e7 * (1 + 0.01 * len(calls)), 0.2)
        return Evaluation(len(calls) - 1, kn, ks, 2e7, 0.2, 0.2, eE, enu, L)

    res = paper_descent(ev, (1e7, 3e6), max_evals=4)
    assert not res.success and res.status == 1 and res.nfev == 4
    assert res.fun == min(h.error for h in res.history)
    assert "best point" in res.message


@pytest.mark.parametrize("kw, msg", [
    (dict(E=-1.0, nu=0.2), "E = -1.0"),
    (dict(E=0.0, nu=0.2), "E = 0.0"),
    (dict(E=1e7, nu=0.6), "nu = 0.6"),
    (dict(E=1e7, nu=0.0), "nu = 0.0"),
    (dict(E=1e7, nu=math.nan), "nu = nan"),
    (dict(E=1e7, nu=0.2, beta1=0.7, beta2=0.7), "beta1 + beta2"),
])
def test_unreachable_targets_refused(kw, msg):
    from calib.errors import CalibError

    with pytest.raises(CalibError, match=msg.replace("+", r"\+")):
        Target(dim=2, convention="paper", **kw)


def test_every_named_method_runs_and_every_run_is_named():
    """The behaviour-free table (names, options) and the runnable one list the same methods, in order."""
    from calib.method_specs import METHOD_SPECS
    from calib.methods import METHODS

    assert list(METHODS) == list(METHOD_SPECS) == ["scaled", "paper"]
    assert all(METHODS[n].spec is METHOD_SPECS[n] and callable(METHODS[n].run) for n in METHODS)
    assert [o.field for o in METHODS["paper"].options] == ["alpha_n", "alpha_s", "eta_n", "eta_s"]
