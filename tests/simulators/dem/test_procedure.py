"""Compaction and small-strain tests of the numba DEM end to end, on small packings."""

import numba
import numpy as np
import pytest

from simulators.contacts import contacts_from_geometry
from simulators.dem.simulator import NumbaDEM
from simulators.errors import ConvergenceError, SetupError
from simulators.measure import measure_elastic
from simulators.io import load_packing, write_npz
from simulators.packing import Material
from simulators.registry import get_simulator
from simulators.spec import PackingSpec, RadiusSpec, TestParams

SIM = NumbaDEM()


def small_spec(**kw):
    base = dict(dim=2, n=120, radius=RadiusSpec("uniform", 0.08, 0.12), seed=3,
                material=Material(kn=1e8, ks=5e7, friction=0.2))
    base.update(kw)
    return PackingSpec(**base)


def test_registered_under_numba():
    assert isinstance(get_simulator("numba"), NumbaDEM) or get_simulator("numba").name == "numba"


def test_compaction_reaches_stress_and_is_deterministic():
    spec = small_spec()
    a = SIM.make_packing(spec)
    b = SIM.make_packing(spec)
    for f in ("positions", "radii", "box", "velocities", "spins", "contact_pairs", "contact_shear"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    assert a.meta["engine"] == "numba" and a.meta["seed"] == 3
    assert a.meta["initial_friction"] == 0.2 and a.meta["steps"] > 0
    # the wall stresses are at the target: recompute them from the saved overlaps
    for ax in range(2):
        L_other = a.lengths[1 - ax]
        lo = np.clip(a.radii - (a.positions[:, ax] - a.box[ax, 0]), 0, None).sum() * a.material.kw
        hi = np.clip(a.radii - (a.box[ax, 1] - a.positions[:, ax]), 0, None).sum() * a.material.kw
        assert lo / L_other == pytest.approx(1e6, rel=spec.stress_tolerance)
        assert hi / L_other == pytest.approx(1e6, rel=spec.stress_tolerance)
    c = SIM.make_packing(spec.replace(seed=4))
    assert not np.array_equal(a.positions, c.positions)


def test_compaction_budget_exceeded_raises():
    with pytest.raises(ConvergenceError, match="max_steps"):
        SIM.make_packing(small_spec(max_steps=400))


def test_bad_option_is_named():
    with pytest.raises(SetupError, match="dt_safetyy"):
        SIM.make_packing(small_spec(options={"dt_safetyy": 0.1}))
    with pytest.raises(SetupError, match="neighbour"):
        SIM.run_test(SIM.make_packing(small_spec()), "fixed_lateral",
                     TestParams(options={"neighbour": "octree"}))


def test_saved_packing_keeps_full_state(tmp_path, packing2d):
    path = tmp_path / "p.npz"
    write_npz(packing2d, path)
    q = load_packing(path)
    for f in ("positions", "velocities", "spins", "contact_pairs", "contact_shear", "box"):
        assert np.array_equal(getattr(packing2d, f), getattr(q, f)), f
    # the history holds every force-carrying contact, with shear springs, and wall contacts
    c = contacts_from_geometry(q)
    on = c.normal_force > 0
    assert (packing2d.contact_pairs[:, 1] >= 0).sum() == on.sum()
    assert np.any(np.abs(q.contact_shear).sum(axis=1) > 0)
    assert np.any(packing2d.contact_pairs[:, 1] < 0)
    params = TestParams(kn=1e8, ks=5e7, strain=2e-4)
    r1 = SIM.run_test(packing2d, "fixed_lateral", params)
    r2 = SIM.run_test(q, "fixed_lateral", params)
    assert np.array_equal(r1.axial_stress, r2.axial_stress)


def test_retest_is_deterministic_and_smooth_in_ks(packing2d):
    params = TestParams(kn=1e8, ks=5e7, strain=2e-4)
    a = SIM.run_test(packing2d, "constant_stress", params)
    b = SIM.run_test(packing2d, "constant_stress", params)
    assert np.array_equal(a.axial_stress, b.axial_stress) and a.slope == b.slope
    # slopes vary smoothly with Ks: within 2e-3 of a quadratic through five values (contact
    # events at discrete steps leave about 1e-3 of relative noise on a 200-disc packing)
    ks = np.linspace(4e7, 6e7, 5)
    s = np.array([SIM.run_test(packing2d, "constant_stress", params.replace(ks=k)).slope for k in ks])
    assert np.all(np.diff(s) > 0)
    fit = np.polyval(np.polyfit(ks, s, 2), ks)
    assert np.max(np.abs(s - fit) / s) < 2e-3


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
@pytest.mark.parametrize("neighbour", ["cells", "kdtree"])
def test_bitwise_identical_for_any_thread_count(packing2d, neighbour):
    """The parallel kernels (pairs, gather, cell list) give the same bits on 1 and 2 threads.

    Kept short: on a busy machine every parallel region on 2 threads can cost milliseconds.
    """
    from simulators.dem.options import resolve
    from simulators.dem.state import DEMState

    out = []
    for t in (1, 2):
        st = DEMState.from_packing(packing2d, packing2d.material.replace(friction=1.0, kn=1.5e8),
                                   resolve({"threads": t, "neighbour": neighbour, "skin": 0.1}))
        st.wall_mode[:] = 2
        st.wall_target[:] = 1e6
        st.run(200)
        assert st.rebuilds > 1  # the lists were rebuilt on the way
        out.append((st.x.copy(), st.v.copy(), st.w.copy(), st.shear.copy(), st.box.copy()))
    for a, b in zip(*out):
        assert np.array_equal(a, b)


def test_rate_independent_elastic_response_and_unload_returns():
    """Halving the default strain rate changes E and nu by < 1 %; unloading returns within 1 %."""
    spec = PackingSpec(dim=2, n=500, radius=RadiusSpec("mono", 0.1), seed=1,
                       material=Material(kn=1e8, ks=5e7, friction=0.1))
    p = SIM.make_packing(spec)
    params = TestParams(kn=1e8, ks=5e7, unload=True)
    fast = measure_elastic(SIM, p, params, "intrinsic")
    rate = fast.constant.extra["strain_rate"]
    slow = measure_elastic(SIM, p, params.replace(strain_rate=0.5 * rate), "intrinsic")
    assert slow.E == pytest.approx(fast.E, rel=0.01)
    assert slow.nu == pytest.approx(fast.nu, rel=0.01)
    assert slow.nu_direct == pytest.approx(fast.nu_direct, rel=0.01)
    for r in (fast.constant, fast.fixed):
        assert r.returned and abs(r.slope_unload / r.slope - 1) < 0.01
    # the two ways to nu agree (Eq. 27 vs lateral strain), to the accuracy of a small packing
    assert fast.nu == pytest.approx(fast.nu_direct, abs=0.03)
    st = fast.stats
    assert st.n_contacts > 0 and 0.05 < st.porosity < 0.3 and st.coordination > 3


def test_3d_packing_tests(packing3d):
    res = measure_elastic(SIM, packing3d, TestParams(kn=1e8, ks=5e7, strain=2e-4), "3d")
    assert res.E > 0 and 0.0 < res.nu < 0.5
    assert res.nu == pytest.approx(res.nu_direct, abs=0.05)
    assert res.constant.contacts.branch.shape[1] == 3
    assert res.constant.engine == "numba" and res.constant.steps > 0


def test_stiffness_ramp_is_reversible(packing2d):
    """Retest with other stiffnesses: the quasi-static ramp Kn -> 2.5 Kn -> Kn returns the state."""
    from simulators.dem import procedures
    from simulators.dem.options import resolve
    from simulators.dem.state import DEMState

    m0 = packing2d.material.replace(friction=1.0)
    st = DEMState.from_packing(packing2d, m0, resolve({}))
    procedures.equilibrate(st, 1e6, 1e-4, 1e-5, 400_000, 200, "eq", min_steps=1000)
    area0, nc0 = float(np.prod(st.box[:, 1] - st.box[:, 0])), st.contact_list().n
    stiff = m0.replace(kn=2.5 * m0.kn, wall_kn=2.5 * m0.kn)
    assert procedures.ramp_stiffness(st, stiff, 1e6, 50.0, "up") > 0
    procedures.equilibrate(st, 1e6, 1e-4, 1e-5, 400_000, 200, "eq", min_steps=1000)
    area1 = float(np.prod(st.box[:, 1] - st.box[:, 0]))
    assert area1 > area0  # smaller overlaps under the same stress
    nc1 = st.contact_list().n
    assert nc1 < 0.9 * nc0  # and weak contacts open (measured 366 -> 299, AMD EPYC)
    procedures.ramp_stiffness(st, m0, 1e6, 50.0, "down")
    procedures.equilibrate(st, 1e6, 1e-4, 1e-5, 400_000, 200, "eq", min_steps=1000)
    assert float(np.prod(st.box[:, 1] - st.box[:, 0])) == pytest.approx(area0, rel=1e-3)
    # most of the contacts that opened close again: measured 359 of 366 (7 of the 67 opened stay
    # open, AMD EPYC); the bound is a quarter of those opened, not a fixed share of all (the old
    # 2% of 366 sat on the measured 1.9%)
    assert abs(st.contact_list().n - nc0) <= 0.25 * (nc0 - nc1)
    assert np.all(np.abs(st.wall_stress() / 1e6 - 1) < 1e-3)


def test_2d_springs_are_tangent_capped_and_survive_a_save(packing2d):
    """The 2D spring is stored as a scalar along the tangent; the force vectors it reports lie in
    the tangent of the last evaluation, obey |Fs| <= mu Fn, and a state -> packing -> state
    round trip gives back the same springs (to rounding)."""
    from simulators.dem.options import resolve
    from simulators.dem.state import DEMState

    mu = 0.03  # below the springs' mobilisation after compaction at 0.1: some slide, some stick
    opts = resolve({"threads": 1})
    st = DEMState.from_packing(packing2d, packing2d.material.replace(friction=mu), opts)
    st.wall_mode[:] = 2
    st.wall_target[:] = 1e6
    st.v[:, 0] += 0.02 * np.sin(7.0 * st.x[:, 1])  # shear the packing a little: springs load, some slide
    st.run(400)
    on = st.fnp > 0
    fs, fn = st.shear[on], st.fnp[on]
    n = (st.fpair[on] - fs) / fn[:, None]  # the normal of the last evaluation: fpair = fn n + Fs
    assert np.allclose(np.hypot(n[:, 0], n[:, 1]), 1.0, atol=1e-12)
    assert np.max(np.abs(np.sum(n * fs, axis=1))) <= 1e-12 * np.max(np.abs(fs))
    mag = np.hypot(fs[:, 0], fs[:, 1])
    assert np.all(mag <= mu * fn * (1 + 1e-12))
    assert np.any(mag >= mu * fn * (1 - 1e-12)) and np.any(mag > 0)  # some slide, some stick

    # the reloaded state evaluates its forces at the saved positions, one step on from the last
    # evaluation: each spring comes back as it was, capped at the new mu Fn
    back = DEMState.from_packing(st.to_packing(1e6, {}), st.material, opts)
    new = {(i, j): (s, f) for i, j, s, f in zip(back.pi, back.pj, back.sh[0], back.fnp)}
    old = list(zip(st.pi[on], st.pj[on], st.sh[0][on]))
    assert all((i, j) in new for i, j, _ in old)
    got = np.array([new[i, j][0] for i, j, _ in old])
    cap = mu * np.array([new[i, j][1] for i, j, _ in old])
    s0 = np.array([s for _, _, s in old])
    assert np.allclose(got, np.sign(s0) * np.minimum(np.abs(s0), cap), rtol=1e-12, atol=0)
    assert np.any(np.abs(s0) < cap) and np.any(np.abs(s0) > cap)
