"""The uniqueness scan (calib/uniqueness.py): every Ks/Kn branch that meets the target.

Cases built to have two branches: the kinematic model (in 2D the slope ratio n = 1/(1 - nu2^2) of
Eqs. 26-27 is blind to the sign of nu2, so the auxetic nu2 = -0.2 at Ks/Kn > 1 meets nu = 0.2 too,
in every 2D convention; only the lateral strain tells them apart), and the synthetic engine with nu*(Ks/Kn) = 0.1 + 0.05
log10(Ks/Kn)^2 (0.2 at Ks/Kn = 10^-sqrt(2) and 10^sqrt(2)). One branch: a default-like real case on the linear engine (200 discs compacted
at the default case's stiffness, 1 MPa, E = 10 MPa, nu = 0.2). (The 600-disc default case has a
second, non-auxetic branch at Ks/Kn ~ 12: docs/uncertainty.md.)
"""

import math

import pytest

from calib.calibrate import run_calibration
from calib.settings import Settings
from calib.uniqueness import scan
from simulators.io import write_npz
from simulators.packing import Material
from simulators.registry import get_simulator
from simulators.spec import PackingSpec, RadiusSpec

from . import synthetic


def _synthetic_case(tmp_path, nu_of, convention="paper"):
    sim = synthetic.Synthetic(sigma_E=0.0, sigma_nu=0.0, nu_of=nu_of, convention=convention)
    s = Settings(simulator="synthetic", E=1e7, nu=0.2, n=16, stress=1e5, estimate="parameter",
                 packing_parameter=0.34, surrogate="none", tol=1e-8, convention=convention)
    from calib.problem import make_spec

    f = tmp_path / "p.npz"
    write_npz(sim.make_packing(make_spec(s, 1e7, 3e6)), f)
    return sim, s, str(f)


def test_both_branches_of_a_case_built_to_have_two(tmp_path):
    sim, s, f = _synthetic_case(tmp_path, lambda r: 0.1 + 0.05 * math.log10(r) ** 2)
    r1 = 10 ** -math.sqrt(2)
    kn1 = 1e7 / sim.material(1.0, r1)[0]
    sr = scan(s, {"kn": kn1, "ks": kn1 * r1}, f, engine="synthetic", sim=sim)
    assert [b["converged"] for b in sr.branches] == [True, True]
    assert [b["ratio"] for b in sr.branches] == pytest.approx([r1, 10 ** math.sqrt(2)], rel=1e-3)
    for b in sr.branches:  # each one meets the target: E* = E, nu* = nu
        assert b["E"] == pytest.approx(1e7, rel=1e-3) and b["nu"] == pytest.approx(0.2, rel=1e-3)
    assert sr.returned == 0
    w = {x["code"]: x for x in sr.warnings}
    assert w["several_branches"]["count"] == 2 and "the one returned" in w["several_branches"]["message"]


@pytest.mark.parametrize("convention", ["paper", "intrinsic"])
def test_the_kinematic_models_own_auxetic_branch(tmp_path, convention):
    sim, s, f = _synthetic_case(tmp_path, None, convention)
    kn, ks = sim.truth(1e7, 0.2)
    sr = scan(s, {"kn": kn, "ks": ks}, f, engine="synthetic", sim=sim)
    assert [b["converged"] for b in sr.branches] == [True, True] and sr.returned == 0
    first, second = sr.branches
    assert first["ratio"] == pytest.approx(ks / kn, rel=1e-3) and not first["auxetic"]
    assert second["ratio"] > 1 and second["auxetic"] and second["lateral_ratio"] < 0
    codes = {x["code"]: x for x in sr.warnings}
    assert "several_branches" not in codes and codes["auxetic_branch"]["count"] == 1


def test_default_like_case_on_the_linear_engine_has_one_branch(tmp_path):
    spec = PackingSpec(dim=2, n=150, radius=RadiusSpec("mono", 0.1), seed=1, stress=1e6,
                       material=Material(kn=7.6e6, ks=2.5e6, friction=0.1))
    f = tmp_path / "p.npz"
    write_npz(get_simulator("numba").make_packing(spec), f)
    s = Settings(simulator="linear", packing=str(f), E=1e7, nu=0.2, guess_convention="intrinsic", tol=1e-6)
    res, _ = run_calibration(s, get_simulator("linear"))
    assert res.success
    sr = scan(s, res.x, str(f), ratios=(0.2, 0.5, 1.5, 5.0, 15.0, 50.0))
    assert len([b for b in sr.branches if b["converged"]]) == 1 and sr.returned == 0
    b = sr.branches[0]
    assert b["ratio"] == pytest.approx(res.x["ks"] / res.x["kn"], rel=0.02)
    assert min(p["nu"] for p in sr.points if p["status"] == "ok") < 0.1  # nu* dips far below the target ...
    assert max(p["nu"] for p in sr.points if p["status"] == "ok" and p["ratio"] > 3) < 0.2  # ... and stays below
