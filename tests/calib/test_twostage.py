"""Two-stage calibration (calib/twostage.py): the linear engine searches, numba judges.

Known answer as in test_end_to_end.py: the E*, nu* that numba itself measures at (Kn, Ks) on a
small real packing (2D: 160 discs, 3D: 200 spheres, 0.1 MPa; on 120 spheres the linear engine finds
the packing singular and the run falls back, as it should). The two-stage run must reach
L < tol with at most 2 numba evaluations and land on the direct method's stiffnesses to the
precision the tolerance allows (L < 1e-5 bounds E* and nu* to ~0.5%, so Kn, Ks to ~1-3%).
"""

import pytest

from calib.calibrate import run_calibration
from calib.result import Status
from calib.rundir import RunDirectory
from calib.settings import Settings
from simulators.io import write_npz
from simulators.measure import measure_elastic
from simulators.packing import Material
from simulators.registry import get_simulator
from simulators.spec import PackingSpec, RadiusSpec, TestParams

STRESS = 1e5
CASES = {2: dict(n=160, r=0.1, seed=3, kn=8e7, ks=3e7, conv="paper"),
         3: dict(n=200, r=0.25, seed=5, kn=8e7, ks=3e7, conv="3d")}


@pytest.fixture(scope="module", params=[2, 3])
def case(request, tmp_path_factory):
    dim = request.param
    c = CASES[dim]
    sim = get_simulator("numba")
    spec = PackingSpec(dim=dim, n=c["n"], radius=RadiusSpec("mono", c["r"]), seed=c["seed"], stress=STRESS,
                       material=Material(kn=1e8, ks=5e7, friction=0.1))
    p = sim.make_packing(spec)
    f = tmp_path_factory.mktemp("pk") / f"p{dim}.npz"
    write_npz(p, f)
    truth = measure_elastic(sim, p, TestParams(kn=c["kn"], ks=c["ks"], stress=STRESS), c["conv"])
    return dim, f, truth


def _settings(dim, f, truth, **kw):
    base = dict(simulator="numba", dim=dim, E=truth.E, nu=truth.nu, convention=CASES[dim]["conv"],
                packing=str(f), method="scaled", mode="retest", estimate="packing",
                guess_convention="intrinsic" if dim == 2 else None, tol=1e-5, max_evals=8, stress=STRESS)
    return Settings(**{**base, **kw})


def test_two_stage_needs_at_most_two_dynamic_evaluations_and_agrees_with_the_direct_method(case, tmp_path):
    dim, f, truth = case
    sim = get_simulator("numba")
    two, _ = run_calibration(_settings(dim, f, truth), sim, RunDirectory(tmp_path / "two"))
    direct, _ = run_calibration(_settings(dim, f, truth, surrogate="none"), sim)
    assert two.success and direct.success, (two.message, direct.message)
    assert two.nfev <= 2 and all(h.engine == "numba" for h in two.history)
    assert two.surrogate["evaluations"] >= 2 and two.surrogate["stages"]
    assert two.x["kn"] == pytest.approx(direct.x["kn"], rel=0.02)
    assert two.x["ks"] == pytest.approx(direct.x["ks"], rel=0.05)
    rows = RunDirectory(tmp_path / "two").read_history()
    assert {r.engine for r in rows} == {"linear", "numba"}  # the history says which engine gave each row
    assert [(r.kn, r.ks) for r in rows if r.engine == "numba"] == [(h.kn, h.ks) for h in two.history]


def test_interrupted_two_stage_run_resumes_to_the_same_answer(case, tmp_path):
    dim, f, truth = case
    sim = get_simulator("numba")
    s = _settings(dim, f, truth, tol=1e-7)  # tight: more than one stage
    full, _ = run_calibration(s, sim, RunDirectory(tmp_path / "a"))

    def stop_after_first(ev, res, cached):
        raise KeyboardInterrupt

    rd = RunDirectory(tmp_path / "b")
    part, _ = run_calibration(s, sim, rd, on_evaluation=stop_after_first)
    assert part.status is Status.INTERRUPTED and part.nfev == 1
    resumed, _ = run_calibration(s, sim, rd)
    assert resumed.x == full.x and resumed.nfev == full.nfev
    assert [h.error for h in resumed.history] == [h.error for h in full.history]
    assert len(rd.read_history()) == len(RunDirectory(tmp_path / "a").read_history())  # nothing twice


def test_fallback_is_taken_and_said_when_the_surrogate_cannot_serve(case, tmp_path, caplog):
    """A surrogate search budget of one evaluation cannot converge: the run falls back to the
    direct method on numba from the best point, and says so."""
    import calib.twostage as ts

    dim, f, truth = case
    old = ts.SURROGATE_MAX_EVALS
    ts.SURROGATE_MAX_EVALS = 1
    try:
        res, _ = run_calibration(_settings(dim, f, truth), get_simulator("numba"))
    finally:
        ts.SURROGATE_MAX_EVALS = old
    assert res.surrogate.get("fallback") and "did not reach" in res.surrogate["fallback"]
    assert res.warnings[0]["code"] == "surrogate_fallback"
    assert "continuing with the scaled method" in caplog.text
    assert res.success and all(h.engine == "numba" for h in res.history)


def test_judged_evaluations_unload_and_the_run_keeps_both_branches(case, tmp_path):
    """Every numba (judge) evaluation runs the unloading branch too (the check that the answer is
    elastic at the tested strain): the run's curves.csv has load and unload rows of both tests, and
    the loading branch, hence E*, nu*, is the same bit for bit as a test without unloading."""
    from calib.curves import read_curves_csv
    from calib.runfiles import curves_caption, write_run_files

    dim, f, truth = case
    s = _settings(dim, f, truth)
    sim = get_simulator("numba")
    rd = RunDirectory(tmp_path / "run")
    res, last = run_calibration(s, sim, rd)
    assert res.success and last is not None
    assert all(t.slope_unload is not None for t in (last.constant, last.fixed))
    write_run_files(rd, res, last, s, "t")
    rows = read_curves_csv(rd.path / "curves.csv")
    assert {(r["test"], r["branch"]) for r in rows} == {(t, b) for t in ("constant_stress", "fixed_lateral")
                                                         for b in ("load", "unload")}
    # the unloading branch goes back from the test's strain to the start (within a sample, strain / 60)
    for t in ("constant_stress", "fixed_lateral"):
        eps = [r["axial_strain"] for r in rows if r["test"] == t]
        assert max(eps) == pytest.approx(s.strain, rel=0.05) and abs(eps[-1]) < 0.03 * s.strain
    from simulators.io import load_packing

    loaded_only = measure_elastic(sim, load_packing(f), TestParams(kn=res.x["kn"], ks=res.x["ks"], stress=STRESS),
                                  s.convention if dim == 2 else "3d")
    assert (res.history[-1].E, res.history[-1].nu) == (loaded_only.E, loaded_only.nu)
    assert curves_caption(res, last).startswith(f"numba evaluation {res.history[-1].index} (the answer)")
