"""The calibrator through a real engine (numba DEM) on a small real packing.

The scaled method alone (``surrogate="none"``; the two-stage run is tests/calib/test_twostage.py).
Known answer: the E* and nu* that the engine itself measures at (Kn, Ks) = (8e7, 3e7) on this
packing; the calibrator, started from the analytical guess, must find those stiffnesses again.

The known answer is unique only while E(Kn, Ks) is smooth. Each evaluation re-equilibrates the
packing at its own stiffnesses, and at 1 MPa (overlaps 2.5% of the radius) a 1-2% change of Kn
opens or closes contacts of these 160 discs, so E jumps. Over seeds 1-6 the recovered stiffnesses
were then up to 4% (Kn) and 9% (Ks) off, with E* and nu* matched to 0.1%. At 0.1 MPa the overlaps
are ten times smaller, and all six seeds recover Kn to 0.3% and Ks to 1% in 3-7 evaluations.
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

KN_TRUE, KS_TRUE = 8e7, 3e7
STRESS = 1e5  # Pa; see the module docstring


@pytest.fixture(scope="module")
def small_packing(tmp_path_factory):
    sim = get_simulator("numba")
    spec = PackingSpec(dim=2, n=160, radius=RadiusSpec("mono", 0.1), seed=3,
                       material=Material(kn=1e8, ks=5e7, friction=0.1), stress=STRESS)
    p = sim.make_packing(spec)
    f = tmp_path_factory.mktemp("pk") / "p.npz"
    write_npz(p, f)
    truth = measure_elastic(sim, p, TestParams(kn=KN_TRUE, ks=KS_TRUE, stress=STRESS), "paper")
    return f, truth


def _settings(f, truth, **kw):
    base = dict(simulator="numba", dim=2, E=truth.E, nu=truth.nu, convention="paper", packing=str(f),
                method="scaled", mode="retest", estimate="packing", guess_convention="intrinsic",
                tol=1e-5, max_evals=8, stress=STRESS, surrogate="none")
    return Settings(**{**base, **kw})


def test_scaled_recovers_known_stiffnesses(small_packing, tmp_path):
    f, truth = small_packing
    res, last = run_calibration(_settings(f, truth), get_simulator("numba"), RunDirectory(tmp_path / "run"))
    assert res.success, res.message
    assert res.nfev <= 7  # 3-7 over seeds 1-6 (module docstring)
    assert res.x["kn"] == pytest.approx(KN_TRUE, rel=0.01)
    assert res.x["ks"] == pytest.approx(KS_TRUE, rel=0.03)
    assert last is not None and last.E == pytest.approx(truth.E, rel=2e-3)
    # the history file holds every evaluation, in order
    rows = RunDirectory(tmp_path / "run").read_history()
    assert [(r.kn, r.ks) for r in rows] == [(h.kn, h.ks) for h in res.history]


def test_resumed_run_equals_uninterrupted(small_packing, tmp_path):
    f, truth = small_packing
    s = _settings(f, truth, tol=1e-5)
    sim = get_simulator("numba")
    full, _ = run_calibration(s, sim, RunDirectory(tmp_path / "a"))

    def interrupt_after_two(ev, res, cached):
        if ev.index == 1:
            raise KeyboardInterrupt

    rd = RunDirectory(tmp_path / "b")
    part, _ = run_calibration(s, sim, rd, on_evaluation=interrupt_after_two)
    assert part.status is Status.INTERRUPTED and part.nfev == 2
    resumed, _ = run_calibration(s, sim, rd)
    assert resumed.x == full.x and resumed.nfev == full.nfev
    assert [h.error for h in resumed.history] == [h.error for h in full.history]
    assert len(rd.read_history()) == full.nfev  # nothing evaluated twice
