"""Packings in and out of LAMMPS: the seeded cloud, the compacted state with its contacts, files."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("lammps")

import simulators.lammps.simulator as lsim  # noqa: E402
from simulators.contacts import contacts_from_geometry, packing_stats  # noqa: E402
from simulators import generate  # noqa: E402
from simulators.dem.simulator import NumbaDEM  # noqa: E402
from simulators.io import load_packing, write_lammps_data  # noqa: E402
from simulators.measure import measure_elastic  # noqa: E402
from simulators.packing import Material  # noqa: E402
from simulators.spec import PackingSpec, RadiusSpec, TestParams  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
SPEC = PackingSpec(dim=2, n=150, radius=RadiusSpec("uniform", 0.08, 0.12), seed=3,
                   material=Material(kn=1e8, ks=5e7, friction=0.1))


def test_one_seed_gives_the_numba_engine_s_cloud(monkeypatch):
    seen = {}

    def capture(job, packing, progress=None):
        seen["job"], seen["cloud"] = job, packing
        raise RuntimeError("captured")

    monkeypatch.setattr(lsim, "run_job", capture)
    with pytest.raises(RuntimeError, match="captured"):
        lsim.LammpsDEM().make_packing(SPEC)
    x, r, box = generate.random_assembly(SPEC)
    assert np.array_equal(seen["cloud"].positions, x) and np.array_equal(seen["cloud"].radii, r)
    assert np.array_equal(seen["cloud"].box, box)
    assert seen["job"]["law"]["mu"] == 0.1 and seen["job"]["kind"] == "pack"


@pytest.fixture(scope="module")
def lammps_packing():
    return lsim.LammpsDEM().make_packing(SPEC)


def test_compacted_packing_is_a_full_stiffcal_packing(lammps_packing):
    p = lammps_packing
    assert p.n == SPEC.n and p.stress == 1e6 and p.material.friction == 0.1
    m = p.meta
    assert m["engine"] == "lammps" and m["seed"] == 3 and m["ranks"] == 1 and m["lammps_version"] >= 20250722
    assert 0.1 < p.porosity < 0.25 and m["steps"] > 0 and m["unbalanced"] < 1e-3
    # the walls hold the confining stress: the overlaps with each wall carry 1 MPa within 1%
    for a in range(2):
        for s in range(2):
            gap = p.positions[:, a] - p.box[a, 0] if s == 0 else p.box[a, 1] - p.positions[:, a]
            force = 1e8 * np.clip(p.radii - gap, 0, None).sum()
            assert force / p.lengths[1 - a] == pytest.approx(1e6, rel=0.01)
    # the contact history: every touching pair once, shear springs within the Coulomb cap
    pairs = p.contact_pairs[p.contact_pairs[:, 1] >= 0]
    geo = contacts_from_geometry(p)
    assert np.array_equal(pairs, np.stack([geo.i, geo.j], axis=1))
    assert np.all(np.linalg.norm(geo.shear_force, axis=1) <= 0.1 * geo.normal_force * (1 + 1e-6))
    assert np.any(geo.shear_force != 0)
    walls = p.contact_pairs[p.contact_pairs[:, 1] < 0]
    assert set(np.unique(walls[:, 1])) == {-1, -2, -3, -4}
    assert packing_stats(p).coordination > 3.0


def test_lammps_packing_is_tested_by_numba(lammps_packing):
    res = measure_elastic(NumbaDEM(), lammps_packing, TestParams(kn=1e8, ks=5e7, strain=2e-4))
    assert res.E > 0 and 0 < res.nu < 0.5


def test_data_file_round_trip_through_lammps(tmp_path, lammps_packing):
    """A stiffcal packing written as a LAMMPS data file is what LAMMPS reads: positions to 1e-12."""
    p = lammps_packing.replace(velocities=np.zeros((lammps_packing.n, 2)))
    tr = lsim.trajectory(p, 1, 1, {"dt": 1e-15})  # one step of 1e-15 s: nothing moves
    assert np.max(np.abs(tr["x"][0][:, :2] - p.positions)) <= 1e-12 * np.max(np.abs(p.positions))
    assert np.all(tr["x"][0][:, 2] == 0)
    f = tmp_path / "specimen.data"
    write_lammps_data(p, f)
    q = load_packing(f, stress=1e6)
    assert np.array_equal(q.positions, p.positions) and np.array_equal(q.radii, p.radii)
    assert np.array_equal(q.box, p.box)


def test_cli_tests_a_lammps_data_file(tmp_path, packing2d):
    f = tmp_path / "specimen.data"
    write_lammps_data(packing2d, f)
    out = subprocess.run([sys.executable, "-m", "calib.cli.main", "test", "--packing", str(f), "--stress", "1e6",
                          "--simulator", "lammps", "--kn", "1e8", "--ks", "5e7", "--no-unload", "--json", "--quiet"],
                         capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["engine"] == "lammps" and d["E"] > 0 and 0 < d["nu"] < 0.5
