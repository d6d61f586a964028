"""The ``linear`` plugin: result contract, options, prestress handling, rattlers, bad input."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from simulators.errors import SetupError, UnsupportedError
from simulators.linear.network import network_from_packing
from simulators.linear.simulator import SAMPLES, LinearResponse
from simulators.linear.walltest import wall_response
from simulators.measure import measure_elastic
from simulators.packing import Material, Packing
from simulators.registry import get_simulator
from simulators.results import fit_slope
from simulators.spec import TestParams

KN, KS = 1.0e8, 5.0e7


def jittered_hex(nx: int, ny: int, seed: int, r: float = 0.01, squeeze: float = 4e-3) -> Packing:
    """A polydisperse hexagonal arrangement squeezed between walls: a stable, frictional packing.

    Not in exact equilibrium (that does not matter to the linear response, which is about
    increments); every disc overlaps most of its six neighbours.
    """
    rng = np.random.default_rng(seed)
    a = 2 * r * (1 - squeeze)
    pts = [[(ix + 0.5 * (iy % 2)) * a, iy * a * np.sqrt(3) / 2] for ix, iy in itertools.product(range(nx), range(ny))]
    x = np.array(pts) + rng.normal(0, 0.1 * squeeze * r, (nx * ny, 2))
    rad = r * (1 + 0.5 * squeeze * rng.uniform(-1, 1, nx * ny))
    lo = x.min(axis=0) - rad.min() * (1 - 2 * squeeze)
    hi = x.max(axis=0) + rad.min() * (1 - 2 * squeeze)
    return Packing(x, rad, np.stack([lo, hi], axis=1), Material(kn=KN, ks=KS), stress=1e6)


@pytest.fixture(scope="module")
def packing():
    p = jittered_hex(12, 12, seed=2)
    # add one rattler in the middle of a hole: remove a disc and put a small one there
    x, r = p.positions.copy(), p.radii.copy()
    k = 6 * 12 + 6
    r[k] = 0.3 * r[k]
    return p.replace(positions=x, radii=r)


def test_registered_and_declares_itself():
    sim = get_simulator("linear")
    assert isinstance(sim, LinearResponse)
    assert sim.describe() == {"name": "linear", "version": "1", "dims": [2, 3],
                              "tests": ["constant_stress", "fixed_lateral"], "can_pack": False}


@pytest.mark.parametrize("test", ["constant_stress", "fixed_lateral"])
def test_result_contract(packing, test):
    params = TestParams(kn=KN, ks=KS, unload=True)
    res = LinearResponse().run_test(packing, test, params)
    assert res.engine == "linear" and res.test == test and res.dim == 2 and res.steps == 0
    assert res.n_loading == SAMPLES and len(res.axial_strain) == 2 * SAMPLES - 1
    assert res.axial_strain[SAMPLES - 1] == pytest.approx(params.strain)
    s = fit_slope(res.axial_strain[:SAMPLES], res.axial_stress[:SAMPLES])
    assert s == pytest.approx(res.slope, rel=1e-12) and res.slope > 0
    assert res.slope_unload == res.slope and res.returned is True
    lr = -fit_slope(res.axial_strain[:SAMPLES], res.lateral_strain[:SAMPLES])
    assert lr == pytest.approx(res.lateral_ratio, rel=1e-9, abs=1e-15)
    assert res.extra["removed_particles"] >= 1  # the small disc is a rattler
    assert res.extra["residual"] < 1e-8
    assert res.stats.n_particles == packing.n
    # the reference axial stress is that of the packing's wall forces
    F = packing.material.kw * np.clip(packing.radii - (packing.positions[:, 1] - packing.box[1, 0]), 0, None)
    assert res.axial_stress[0] == pytest.approx(0.5 * (F.sum() + _hi_force(packing)) / packing.lengths[0], rel=1e-12)
    if test == "fixed_lateral":
        assert res.lateral_ratio == 0.0


def _hi_force(p):
    return float((p.material.kw * np.clip(p.radii - (p.box[1, 1] - p.positions[:, 1]), 0, None)).sum())


def test_measure_elastic_through_linear(packing):
    r = measure_elastic(LinearResponse(), packing, TestParams(kn=KN, ks=KS), "intrinsic")
    assert r.slope_fixed > r.slope_constant > 0
    assert 0 < r.nu < 0.5 and 0 < r.nu_direct < 0.5
    assert set(r.all_conventions) == {"paper", "intrinsic", "plane-strain"}


def test_retest_keeps_the_packing_forces(packing):
    """Retest at other stiffnesses: the packing's forces stay the prestress.

    Scaling (Kn, Ks, stress) together by lam scales every slope by exactly lam (the prestress
    forces are scaled by the stress ratio); doubling (Kn, Ks) alone at fixed forces halves the
    relative size of the prestress terms to first order.
    """
    sim = LinearResponse()
    base = TestParams(kn=KN, ks=KS, stress=1e6, options={"reequilibrate": False})
    lam = 2.0
    for test in ("constant_stress", "fixed_lateral"):
        a = sim.run_test(packing, test, base)
        b = sim.run_test(packing, test, base.replace(kn=lam * KN, ks=lam * KS, stress=lam * 1e6))
        assert b.slope == pytest.approx(lam * a.slope, rel=1e-10)
        assert b.lateral_ratio == pytest.approx(a.lateral_ratio, rel=1e-8)
        assert b.extra["force_scale"] == pytest.approx(lam)
        assert b.axial_stress[0] == pytest.approx(lam * a.axial_stress[0], rel=1e-12)
        # same forces, doubled stiffness: the reference stress does not follow kn * overlap
        c = sim.run_test(packing, test, base.replace(kn=lam * KN, ks=lam * KS))
        assert c.axial_stress[0] == pytest.approx(a.axial_stress[0], rel=1e-12)
        off = {"geometric": False, "follower": False, "current_area": False, "reequilibrate": False}
        a0 = sim.run_test(packing, test, base.replace(options=off))
        c0 = sim.run_test(packing, test, base.replace(kn=lam * KN, ks=lam * KS, options=off))
        assert c0.slope == pytest.approx(lam * a0.slope, rel=1e-10)  # no prestress: linear in K
        effect_a = a.slope / a0.slope - 1.0
        effect_c = c.slope / c0.slope - 1.0
        assert effect_a != 0.0
        assert effect_c == pytest.approx(effect_a / lam, rel=0.05)


def test_geometric_stiffness_softens(packing):
    sim = LinearResponse()
    p = TestParams(kn=KN, ks=KS)
    with_g = sim.run_test(packing, "fixed_lateral", p).slope
    without = sim.run_test(packing, "fixed_lateral", p.replace(options={"geometric": False})).slope
    assert without > with_g


def test_three_dimensional_packing():
    r = 0.01
    rng = np.random.default_rng(4)
    a = 2 * r * 0.996
    g = np.array(list(itertools.product(range(5), repeat=3)), float)
    x = g * a + rng.normal(0, 1e-5, g.shape)
    rad = r * (1 + 1e-3 * rng.uniform(-1, 1, len(g)))
    box = np.stack([x.min(0) - 0.99 * r, x.max(0) + 0.99 * r], axis=1)
    p = Packing(x, rad, box, Material(kn=KN, ks=KS), stress=1e6)
    res = measure_elastic(LinearResponse(), p, TestParams(kn=KN, ks=KS), "3d")
    assert res.slope_constant > 0 and res.slope_fixed > 0


def test_bad_input(packing):
    sim = LinearResponse()
    with pytest.raises(UnsupportedError, match="triaxial"):
        sim.run_test(packing, "triaxial", TestParams())
    with pytest.raises(SetupError, match="unknown option"):
        sim.run_test(packing, "fixed_lateral", TestParams(options={"bogus": 1}))
    with pytest.raises(SetupError, match="reequilibrate"):
        sim.run_test(packing, "fixed_lateral", TestParams(options={"reequilibrate": "yes"}))
    with pytest.raises(SetupError, match="solver"):
        sim.run_test(packing, "fixed_lateral", TestParams(options={"solver": "cholmod"}))
    with pytest.raises(SetupError, match="stress 0"):
        sim.run_test(packing.replace(stress=0.0), "fixed_lateral",
                     TestParams(stress=1e6, options={"reequilibrate": False}))
    with pytest.raises(SetupError, match="cannot make packings"):
        sim.make_packing(None)


def test_solvers_agree(packing):
    net = network_from_packing(packing)
    out = [wall_response(net, "constant_stress", KN, KS, KN, 1e6, method=m).slope
           for m in ("splu", "spsolve", "splu-colamd", "cg")]
    assert np.ptp(out) < 1e-9 * out[0]


def test_warns_when_the_strain_is_too_large_for_the_overlaps(packing, caplog):
    """Overlaps here are ~4e-3 r: at 5% strain most contacts would open; the engine says so."""
    sim = LinearResponse()
    small = sim.run_test(packing, "constant_stress", TestParams(kn=KN, ks=KS, strain=1e-6))
    assert small.extra["opening_at_strain"] == 0
    with caplog.at_level("WARNING", logger="simulators.linear.simulator"):
        big = sim.run_test(packing, "constant_stress", TestParams(kn=KN, ks=KS, strain=0.05))
    assert big.extra["opening_at_strain"] + big.extra["sliding_at_strain"] > 0.01 * big.extra["contacts_used"]
    assert "not what a dynamic test" in caplog.text


def test_shared_assembly_gives_the_same_answer(packing):
    """The second test reuses the first one's matrix; a fresh copy of the packing does not."""
    sim = LinearResponse()
    params = TestParams(kn=KN, ks=KS)
    sim.run_test(packing, "constant_stress", params)
    reused = sim.run_test(packing, "fixed_lateral", params)
    fresh = sim.run_test(packing.replace(), "fixed_lateral", params)
    assert reused.slope == fresh.slope and reused.extra["unknowns"] == fresh.extra["unknowns"]
    other = sim.run_test(packing, "fixed_lateral", params.replace(kn=2 * KN))
    assert other.slope != reused.slope


def test_retest_far_from_the_compaction_stiffness_warns(packing, caplog):
    sim = LinearResponse()
    keep = {"reequilibrate": False}
    near = sim.run_test(packing, "fixed_lateral", TestParams(kn=1.5 * KN, ks=KS, options=keep))
    # overlaps are about 0.008 r at KN: at 1.5 KN they would shrink by about 0.003 r
    assert 0 < near.extra["retest_overlap_shift"] < 0.02
    with caplog.at_level("WARNING", logger="simulators.linear.simulator"):
        far = sim.run_test(packing, "fixed_lateral", TestParams(kn=0.1 * KN, ks=0.05 * KN, options=keep))
    assert far.extra["retest_overlap_shift"] > 0.02
    assert "first order" in caplog.text


def test_retest_reequilibrates_at_the_new_stiffness(packing):
    """Halving Kn at the same stress: the packing is re-equilibrated (overlaps double)."""
    sim = LinearResponse()
    res = sim.run_test(packing, "fixed_lateral", TestParams(kn=0.5 * KN, ks=KS, stress=1e6))
    assert res.extra["reequilibrated"] is True
    assert res.extra["unbalanced"] < 1e-4 and res.extra["stress_error"] < 1e-3
    assert res.extra["retest_overlap_shift"] == 0.0  # the geometry now fits the stiffness
    # forces are Kn_new * overlap of the new geometry and hold the walls at the stress
    assert res.axial_stress[0] == pytest.approx(1e6, rel=1e-3)
    same = sim.run_test(packing, "fixed_lateral", TestParams(kn=KN, ks=0.5 * KS))
    assert same.extra["reequilibrated"] is False  # only Ks changed: equilibrium holds
