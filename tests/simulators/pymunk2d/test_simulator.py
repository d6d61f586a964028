"""PymunkDEM end to end: compaction, determinism, packing files, errors."""

import numpy as np
import pytest

from simulators.errors import ConvergenceError, SetupError, UnsupportedError
from simulators.io import load_packing, write_npz
from simulators.packing import Material
from simulators.pymunk2d.servo import wall_stresses
from simulators.pymunk2d.simulator import PymunkDEM
from simulators.pymunk2d.world import World
from simulators.pymunk2d.law import wall_forces
from simulators.registry import get_simulator
from simulators.spec import PackingSpec, RadiusSpec, TestParams

SPEC = PackingSpec(n=80, radius=RadiusSpec("uniform", 0.08, 0.12), seed=3,
                   material=Material(kn=1e8, ks=5e7, friction=0.3))


@pytest.fixture(scope="module")
def packed():
    return PymunkDEM().make_packing(SPEC)


def test_registered_under_its_name():
    sim = get_simulator("pymunk")
    assert isinstance(sim, PymunkDEM) and sim.dims == (2,) and sim.can_pack


def test_compaction_reaches_the_stress_and_records_provenance(packed):
    _, wf, nc = wall_forces(packed.positions, packed.radii, packed.box, packed.material.kw)
    np.testing.assert_allclose(wall_stresses(packed.box, wf), SPEC.stress, rtol=SPEC.stress_tolerance)
    assert np.all(nc > 0)
    assert packed.meta["engine"] == "pymunk" and packed.meta["seed"] == 3
    assert packed.meta["initial_friction"] == 0.3 and packed.meta["steps"] > 0
    assert 0.1 < packed.porosity < 0.3
    assert packed.stress == SPEC.stress and packed.material == SPEC.material
    pairs = packed.contact_pairs
    assert np.all(pairs[pairs[:, 1] >= 0, 0] < pairs[pairs[:, 1] >= 0, 1])
    assert set(pairs[pairs[:, 1] < 0, 1]) == {-1, -2, -3, -4}


def test_same_seed_same_packing(packed):
    again = PymunkDEM().make_packing(SPEC)
    np.testing.assert_array_equal(again.positions, packed.positions)
    np.testing.assert_array_equal(again.contact_shear, packed.contact_shear)
    other = PymunkDEM().make_packing(SPEC.replace(seed=4))
    assert other.positions.shape == packed.positions.shape
    assert not np.allclose(other.positions, packed.positions)


def test_saved_packing_keeps_the_shear_history(packed, tmp_path):
    p = tmp_path / "p.npz"
    write_npz(packed, p)
    back = load_packing(p)
    np.testing.assert_array_equal(back.contact_shear, packed.contact_shear)
    # a world built from the file exports the same state (history carried in its scalar form)
    w = World(back, back.material, 1e-5, skin=0.02)
    again = w.packing(back.stress, {})
    np.testing.assert_allclose(again.positions, packed.positions, rtol=0, atol=0)
    pp = packed.contact_pairs[:, 1] >= 0
    ap = again.contact_pairs[:, 1] >= 0
    np.testing.assert_array_equal(again.contact_pairs[ap], packed.contact_pairs[pp])
    np.testing.assert_allclose(again.contact_shear[ap], packed.contact_shear[pp], rtol=1e-12, atol=1e-9)
    assert np.abs(packed.contact_shear).max() > 0


def test_run_test_with_unload(packed):
    # at the default strain 5e-4 the unloading slope is 0.33% off the loading one (measured, AMD
    # EPYC); at 2e-4 it was 0.5-0.7% for 3000-12000 load steps, on the 1% of `returned`
    r = PymunkDEM().run_test(packed, "constant_stress",
                             TestParams(kn=1e8, ks=5e7, strain=5e-4, unload=True, options={"load_steps": 3000}))
    assert r.n_loading < len(r.axial_strain)
    assert r.axial_strain[r.n_loading - 1] == pytest.approx(5e-4, rel=0.02)
    assert abs(r.axial_strain[-1]) < 1e-6
    assert r.slope > 0 and r.slope_unload > 0
    assert r.returned, (r.slope, r.slope_unload)          # elastic: unloading within 1%
    np.testing.assert_allclose(r.lateral_stress, SPEC.stress, rtol=5e-3)
    assert 0.0 < r.lateral_ratio < 0.5
    assert r.steps == r.extra["equilibration_steps"] + r.extra["loading_steps"]


def test_errors_before_work(packed):
    sim = PymunkDEM()
    with pytest.raises(UnsupportedError, match="dim = 3"):
        sim.make_packing(SPEC.replace(dim=3))
    with pytest.raises(UnsupportedError, match="triaxial"):
        sim.run_test(packed, "triaxial", TestParams())
    with pytest.raises(SetupError, match="unknown pymunk engine option.*bogus"):
        sim.run_test(packed, "fixed_lateral", TestParams(options={"bogus": 1}))
    with pytest.raises(SetupError, match="dt_factor"):
        sim.run_test(packed, "fixed_lateral", TestParams(options={"dt_factor": 2.0}))
    with pytest.raises(SetupError, match="strain_rate"):
        sim.run_test(packed, "fixed_lateral", TestParams(strain_rate=100.0))
    with pytest.raises(SetupError, match="initial_porosity"):
        sim.make_packing(SPEC.replace(initial_porosity=0.3))


def test_step_budget_raises_convergence_error():
    with pytest.raises(ConvergenceError, match="max_steps = 200"):
        PymunkDEM().make_packing(SPEC.replace(max_steps=200))


def test_blow_up_is_a_named_error(packed):
    from simulators.errors import BlowUpError
    from simulators.pymunk2d.procedure import servo_to_stress
    from simulators.pymunk2d.simulator import timestep

    mat = packed.material.replace(damping=0.0)
    world = World(packed, mat, 5.0 * timestep(packed.radii, mat, 1.0), skin=0.02)  # far past stability
    with pytest.raises(BlowUpError, match="timestep"):
        servo_to_stress(world, 1e6, 1e-3, 1e-4, 5000, 0.5, 1e-4, "equilibrate")
