"""Packings as data: validation, exact save/load round trip, contact statistics."""

import math

import numpy as np
import pytest

from simulators.contacts import contacts_from_geometry, packing_stats
from simulators.errors import PackingFileError, SetupError
from simulators.io import load_packing, write_npz
from simulators.packing import Material, Packing


def _square_lattice(nx=4, ny=3, r=0.5, overlap=0.01):
    """Discs on a square lattice of spacing 2r - overlap, walls just touching."""
    a = 2 * r - overlap
    x, y = np.meshgrid(np.arange(nx) * a, np.arange(ny) * a, indexing="ij")
    pos = np.column_stack([x.ravel(), y.ravel()]) + r
    box = np.array([[0.0, (nx - 1) * a + 2 * r], [0.0, (ny - 1) * a + 2 * r]])
    return Packing(positions=pos, radii=np.full(nx * ny, r), box=box, material=Material(kn=1e8, ks=5e7))


def test_save_load_round_trip_is_exact(tmp_path):
    p = _square_lattice()
    p = p.replace(velocities=np.arange(24.0).reshape(12, 2), spins=np.arange(12.0)[:, None],
                  contact_pairs=np.array([[0, 1], [2, -1]]), contact_shear=np.array([[1.0, 2.0], [3.0, 4.0]]),
                  meta={"seed": 3, "engine": "test"})
    f = tmp_path / "p.npz"
    write_npz(p, f)
    q = load_packing(f)
    for name in ("positions", "radii", "box", "velocities", "spins", "contact_pairs", "contact_shear"):
        assert np.array_equal(getattr(p, name), getattr(q, name)), name
    assert q.material == p.material and q.meta == p.meta and q.stress == p.stress


def test_lattice_statistics_are_exact():
    p = _square_lattice(nx=4, ny=3)
    st = packing_stats(p)
    assert st.n_contacts == 3 * 3 + 4 * 2  # horizontal + vertical bonds
    assert st.coordination == pytest.approx(2 * 17 / 12)
    assert st.porosity == pytest.approx(1 - 12 * math.pi * 0.25 / p.volume)
    c = contacts_from_geometry(p)
    assert np.allclose(c.normal_force, 1e8 * 0.01)
    assert st.n_rattlers == 0


def test_bad_inputs_name_the_parameter(tmp_path):
    with pytest.raises(SetupError, match="radii"):
        Packing(positions=np.zeros((2, 2)), radii=[0.1, -0.1], box=[[0, 1], [0, 1]], material=Material(1e8, 1e7))
    with pytest.raises(SetupError, match="kn = -1"):
        Material(kn=-1.0, ks=1.0)
    with pytest.raises(SetupError, match="damping"):
        Material(kn=1.0, ks=1.0, damping=1.5)
    bad = tmp_path / "bad.npz"
    bad.write_text("not a zip")
    with pytest.raises(PackingFileError, match="not a readable"):
        load_packing(bad)
    with pytest.raises(PackingFileError, match="does not exist"):
        load_packing(tmp_path / "missing.npz")
