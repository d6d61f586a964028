"""simulators.io: every format round-trips or reads a hand-written file; every bad file says where."""

import ctypes
import os
import sys

import numpy as np
import pytest

from simulators.errors import PackingFileError, SetupError
from simulators.io import (
    detect_format,
    kn_from_stress,
    load_packing,
    packing_digest,
    write_npz,
    write_packing,
)
from simulators.packing import Material, Packing


def _random_packing(dim, n=30, seed=0):
    rng = np.random.default_rng(seed)
    box = np.array([[-1.0, 2.0], [0.5, 3.5], [0.0, 3.0]][:dim])
    return Packing(positions=rng.uniform(box[:, 0] + 0.1, box[:, 1] - 0.1, (n, dim)),
                   radii=rng.uniform(0.05, 0.2, n), box=box, material=Material(kn=2e7, ks=1e7, density=2500.0),
                   stress=3e5, velocities=rng.normal(size=(n, dim)), spins=rng.normal(size=(n, 1 if dim == 2 else 3)),
                   meta={"engine": "test", "seed": seed})


def _same(a, b):
    return np.allclose(a, b, rtol=1e-12, atol=1e-12 * float(np.max(np.abs(a)) or 1.0))


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("fmt", ["npz", "text", "lammps-data"])
def test_round_trip_positions_radii_box(tmp_path, dim, fmt):
    p = _random_packing(dim)
    (path,) = write_packing(p, tmp_path / f"p{dim}.{fmt}", fmt)
    assert path == str(tmp_path / f"p{dim}.{fmt}") and os.listdir(tmp_path) == [f"p{dim}.{fmt}"]
    assert detect_format(path) == fmt
    q = load_packing(path)
    assert q.dim == dim and q.n == p.n
    for name in ("positions", "radii", "box"):
        assert _same(getattr(q, name), getattr(p, name)), name
    if fmt in ("npz", "lammps-data"):
        assert _same(q.velocities, p.velocities) and _same(q.spins, p.spins)
    if fmt == "npz":
        assert q.material == p.material and q.meta == p.meta and q.stress == p.stress
    else:
        assert q.meta["format"] == fmt and q.meta["source"] == os.path.abspath(path)


def test_npz_is_written_to_exactly_the_given_name(tmp_path):
    p = _random_packing(2)
    assert write_npz(p, tmp_path / "p.dat") == str(tmp_path / "p.dat")
    assert sorted(os.listdir(tmp_path)) == ["p.dat"] and detect_format(tmp_path / "p.dat") == "npz"
    assert _same(load_packing(tmp_path / "p.dat").positions, p.positions)


def test_digest_changes_with_the_content(tmp_path):
    import hashlib

    p = _random_packing(2)
    write_npz(p, tmp_path / "a.npz")
    assert packing_digest(tmp_path / "a.npz") == hashlib.sha256((tmp_path / "a.npz").read_bytes()).hexdigest()
    write_npz(p.replace(radii=p.radii * 1.01), tmp_path / "b.npz")
    assert packing_digest(tmp_path / "a.npz") != packing_digest(tmp_path / "b.npz")


def test_format_comes_from_the_content_not_the_name(tmp_path):
    p = _random_packing(3)
    write_packing(p, tmp_path / "specimen.txt", "lammps-data")
    assert detect_format(tmp_path / "specimen.txt") == "lammps-data"
    assert _same(load_packing(tmp_path / "specimen.txt").positions, p.positions)
    (tmp_path / "fake.npz").write_text("0 0 0.1\n")
    with pytest.raises(PackingFileError, match="not a zip archive"):
        load_packing(tmp_path / "fake.npz")


def test_yade_text_hand_written(tmp_path):
    f = tmp_path / "yade.txt"
    f.write_text("#format x_y_z_r_matId\n0.25 0.25 0.25 0.2 0\n0.75\t0.25 0.25 0.21 0\n"
                 "# a comment\n0.25 0.75 0.25 0.22 1\n0.5 0.5 0.75 0.23 1\n")
    assert detect_format(f) == "yade"
    q = load_packing(f, box=[0, 1, 0, 1, 0, 1], stress=1e5)
    assert q.dim == 3 and np.array_equal(q.radii, [0.2, 0.21, 0.22, 0.23])
    assert np.array_equal(q.positions[3], [0.5, 0.5, 0.75]) and np.array_equal(q.box, [[0, 1]] * 3)
    with pytest.raises(PackingFileError, match="no box; pass --box"):
        load_packing(f)
    with pytest.raises(SetupError, match="3D"):
        load_packing(f, box=[0, 1, 0, 1], dim=2)


def test_pfc_csv_hand_written_2d_and_3d(tmp_path):
    f2 = tmp_path / "balls2.csv"
    f2.write_text('"ID","pos_x","pos_y","rad"\n1,0.2,0.2,0.1\n2,0.4,0.2,0.1\n3,0.3,0.37,0.1\n')
    assert detect_format(f2) == "pfc-csv"
    q = load_packing(f2, box="0 0.6 0 0.6".split(), stress=1e6)
    assert q.dim == 2 and np.array_equal(q.positions[2], [0.3, 0.37]) and np.all(q.radii == 0.1)
    f3 = tmp_path / "balls3.csv"
    f3.write_text("id,radius,x,y,z\n1,0.1,0.1,0.1,0.1\n2,0.1,0.3,0.1,0.1\n3,0.1,0.1,0.3,0.1\n4,0.1,0.1,0.1,0.3\n")
    q = load_packing(f3, box=[0, 0.4] * 3)
    assert q.dim == 3 and np.array_equal(q.positions[3], [0.1, 0.1, 0.3])


DATA_3D = """\
LAMMPS data file from somewhere else

4 atoms   # four spheres
1 atom types
0.0 1.0 xlo xhi
0.0 2.0 ylo yhi
-1.0 1.0 zlo zhi
0.0 0.0 0.0 xy xz yz

Masses

1 1.0

Atoms # sphere

3 1 0.4 2000.0 0.5 1.5 0.5 0 0 0
1 1 0.2 2000.0 0.25 0.25 -0.5
2 1 0.3 2000.0 0.75 0.5 0.0   # a comment
4 1 0.5 2000.0 0.5 1.0 0.25
"""


def test_lammps_data_hand_written_3d(tmp_path):
    f = tmp_path / "specimen.data"
    f.write_text(DATA_3D)
    q = load_packing(f)
    assert q.dim == 3 and np.array_equal(q.box, [[0, 1], [0, 2], [-1, 1]])
    assert np.array_equal(q.radii, [0.1, 0.15, 0.2, 0.25])  # sorted by atom ID, radius = diameter / 2
    assert np.array_equal(q.positions[0], [0.25, 0.25, -0.5]) and q.material.density == 2000.0


def test_lammps_2d_files_have_equal_z(tmp_path):
    f = tmp_path / "discs.data"
    f.write_text("discs\n\n3 atoms\n0 1 xlo xhi\n0 1 ylo yhi\n-0.5 0.5 zlo zhi\n\nAtoms # sphere\n\n"
                 "1 1 0.2 1.0 0.2 0.2 0.0\n2 1 0.2 1.0 0.5 0.2 0.0\n3 1 0.2 1.0 0.35 0.45 0.0\n")
    q = load_packing(f)
    assert q.dim == 2 and np.array_equal(q.positions[2], [0.35, 0.45]) and np.array_equal(q.box, [[0, 1], [0, 1]])
    with pytest.raises(PackingFileError, match="at least 4"):  # kept 3D on request: too few spheres
        load_packing(f, dim=3)


DUMP = """\
ITEM: TIMESTEP
0
ITEM: NUMBER OF ATOMS
3
ITEM: BOX BOUNDS ff ff ff
0 1
0 1
0 1
ITEM: ATOMS id type x y z radius
1 1 0.9 0.9 0.9 0.1
2 1 0.9 0.9 0.9 0.1
3 1 0.9 0.9 0.9 0.1
ITEM: TIMESTEP
1000
ITEM: NUMBER OF ATOMS
4
ITEM: BOX BOUNDS ff ff pp
-1.0 1.0
-2.0 2.0
0.0 4.0
ITEM: ATOMS radius z id type y x
0.25 1.0 4 1 0.5 0.5
0.1 3.0 1 1 -1.0 0.25
0.15 2.0 2 1 1.5 -0.5
0.2 0.5 3 1 0.0 0.0
"""


def test_lammps_dump_last_snapshot_any_column_order(tmp_path):
    f = tmp_path / "dump.granular"
    f.write_text(DUMP)
    assert detect_format(f) == "lammps-dump"
    q = load_packing(f)
    assert q.dim == 3 and np.array_equal(q.box, [[-1, 1], [-2, 2], [0, 4]])
    assert np.array_equal(q.radii, [0.1, 0.15, 0.2, 0.25])
    assert np.array_equal(q.positions, [[0.25, -1.0, 3.0], [-0.5, 1.5, 2.0], [0.0, 0.0, 0.5], [0.5, 0.5, 1.0]])
    scaled = tmp_path / "dump.scaled"
    scaled.write_text("ITEM: TIMESTEP\n5\nITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS ff ff pp\n0 2\n0 4\n-0.5 0.5\n"
                      "ITEM: ATOMS id xs ys zs diameter\n1 0.25 0.25 0.5 0.2\n2 0.5 0.25 0.5 0.2\n3 0.5 0.5 0.5 0.2\n")
    q = load_packing(scaled)
    assert q.dim == 2 and np.array_equal(q.positions, [[0.5, 1.0], [1.0, 1.0], [1.0, 2.0]]) and np.all(q.radii == 0.1)


def test_text_with_commas_comments_and_box_header(tmp_path):
    f = tmp_path / "p.txt"
    f.write_text("# x y r\n# box 0 1 0 2\n0.2, 0.2, 0.1\n0.5 0.2 0.1  # trailing comment\n\n0.35,0.4,0.1\n")
    q = load_packing(f)
    assert np.array_equal(q.box, [[0, 1], [0, 2]]) and np.array_equal(q.positions[1], [0.5, 0.2])
    q = load_packing(f, box=[-1, 1, -1, 1])  # an explicit box overrides the header
    assert np.array_equal(q.box, [[-1, 1], [-1, 1]])


def test_kn_from_stress_is_exact_on_a_square_lattice():
    """n x n discs, all overlaps d (walls too): sigma = kn d n / L per unit thickness."""
    n, r, d, sigma = 5, 0.1, 1e-3, 2e5
    a = 2 * r - d
    L = (n - 1) * a + 2 * r - 2 * d
    g = np.arange(n) * a + r - d
    pos = np.array([(x, y) for x in g for y in g])
    kn = kn_from_stress(pos, np.full(n * n, r), np.array([[0, L], [0, L]]), sigma)
    assert kn == pytest.approx(sigma * L / (n * d), rel=1e-12)


def test_imported_material_is_estimated_from_the_stress(tmp_path, packing2d):
    (path,) = write_packing(packing2d, tmp_path / "p.txt", "text")
    q = load_packing(path, stress=packing2d.stress)
    assert q.material.kn == pytest.approx(packing2d.material.kn, rel=1e-2)  # compacted at kn = 1e8
    assert q.meta["kn_source"].startswith("estimated")
    assert load_packing(path).meta["kn_source"] == "placeholder"


BAD = {
    "not a number": ("0.1 0.1 0.1\n0.3 0.1 0.1\n0.2 x 0.1\n", "line 3: expected 3 numbers"),
    "column count": ("0.1 0.1 0.1\n0.3 0.1 0.1 0.5\n0.2 0.3 0.1\n", "line 2: expected 3 numbers like the first"),
    "two columns": ("1 2\n3 4\n", "line 1: expected 3 numbers"),
    "NaN": ("0.1 0.1 0.1\nnan 0.1 0.1\n0.2 0.3 0.1\n", "line 2: particle 1 has a NaN"),
    "inf radius": ("0.1 0.1 0.1\n0.3 0.1 inf\n0.2 0.3 0.1\n", "line 2: radius inf"),
    "zero radius": ("0.1 0.1 0.1\n0.3 0.1 0.1\n0.2 0.3 0\n", "line 3: radius 0.0"),
    "outside": ("0.1 0.1 0.1\n0.3 0.1 0.1\n0.2 1.3 0.1\n", "line 3: particle 2 at x = 0.2, y = 1.3 lies outside"),
    "too few": ("0.1 0.1 0.1\n0.3 0.1 0.1\n", "holds 2 particles; a 2D packing needs at least 3"),
    "empty": ("\n\n", "is empty"),
    "box header": ("# box 0 1 0\n0.1 0.1 0.1\n0.3 0.1 0.1\n0.2 0.3 0.1\n", "line 1: expected 4 numbers after"),
    "lammps count": ("t\n\n4 atoms\n0 1 xlo xhi\n0 1 ylo yhi\n\nAtoms # sphere\n\n1 1 0.2 1 0.1 0.1 0\n",
                     "declares 4 atoms but the Atoms section"),
    "lammps style": ("t\n\n1 atoms\n0 1 xlo xhi\n\nAtoms # atomic\n\n1 1 0.1 0.1 0\n", "line 6: expected 'Atoms # sphere'"),
    "lammps columns": ("t\n\n1 atoms\n0 1 xlo xhi\n\nAtoms\n\n1 1 0.1 0.1 0\n", "line 8: expected 'atom-ID atom-type"),
    "lammps triclinic": ("t\n\n1 atoms\n0 1 xlo xhi\n0.5 0 0 xy xz yz\n", "line 5: expected an orthogonal box"),
    "dump truncated": ("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n4\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\n"
                       "ITEM: ATOMS id x y z radius\n1 0.5 0.5 0.5 0.1\n", "declares 4 atoms but the file ends"),
    "dump radius": ("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\n"
                    "ITEM: ATOMS id x y z\n1 0.5 0.5 0.5\n", "line 9: expected a 'radius' or 'diameter' column"),
    "yade format": ("#format r_x_y_z\n0.1 0 0 0\n", "line 1: expected '#format x_y_z_r'"),
    "pfc row": ("x,y,radius\n0.1,0.1,0.1\n0.3,0.1\n", "line 3: expected 3 comma-separated values"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_files_name_the_line(tmp_path, case):
    text, message = BAD[case]
    f = tmp_path / "bad.txt"
    f.write_text(text)
    with pytest.raises(PackingFileError) as err:
        load_packing(f, box=[0, 1, 0, 1], stress=1e6)
    assert message in str(err.value) and str(f) in str(err.value) and "\n" not in str(err.value)


def test_files_that_are_no_packing(tmp_path):
    with pytest.raises(PackingFileError, match="does not exist"):
        load_packing(tmp_path / "missing.data")
    with pytest.raises(PackingFileError, match="directory"):
        load_packing(tmp_path)
    (tmp_path / "bin").write_bytes(b"\x00\xff\xfe binary")
    with pytest.raises(PackingFileError, match="neither a .npz packing nor text"):
        load_packing(tmp_path / "bin")
    (tmp_path / "p.txt").write_text("0.1 0.1 0.1\n0.3 0.1 0.1\n0.2 0.3 0.1\n")
    with pytest.raises(SetupError, match="has 6 numbers; a 2D packing needs 4"):
        load_packing(tmp_path / "p.txt", box=[0, 1, 0, 1, 0, 1])
    with pytest.raises(SetupError, match="lo < hi"):
        load_packing(tmp_path / "p.txt", box=[0, 1, 1, 0])
    p = _random_packing(2)
    write_npz(p, tmp_path / "p.npz")
    with pytest.raises(SetupError, match="holds its own box"):
        load_packing(tmp_path / "p.npz", box=[0, 1, 0, 1])


def test_writes_are_atomic(tmp_path, monkeypatch):
    p = _random_packing(3)
    with pytest.raises(PackingFileError, match="cannot write"):
        write_packing(p, tmp_path / "no" / "such" / "p.npz")
    assert os.listdir(tmp_path) == []
    target = tmp_path / "p.npz"
    target.write_text("old")

    def fail(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(np, "savez_compressed", fail)
    with pytest.raises(RuntimeError):
        write_npz(p, target)
    assert target.read_text() == "old" and os.listdir(tmp_path) == ["p.npz"]  # untouched, no temporary left


def _lammps():
    """A LAMMPS instance, or skip (the venv's libmpi must be loaded before the module)."""
    lib = os.path.join(sys.prefix, "lib", "libmpi.so.12")
    if os.path.exists(lib):
        ctypes.CDLL(lib, mode=ctypes.RTLD_GLOBAL)
    lammps = pytest.importorskip("lammps")
    try:
        return lammps.lammps(cmdargs=["-log", "none", "-screen", "none"])
    except OSError as exc:  # pragma: no cover - a broken install
        pytest.skip(f"lammps does not start: {exc}")


@pytest.mark.parametrize("dim", [2, 3])
def test_lammps_reads_our_data_file_and_we_read_its_dump_and_data_file(tmp_path, dim):
    p = _random_packing(dim)
    (path,) = write_packing(p, tmp_path / "p.data", "lammps-data")
    lmp = _lammps()
    try:
        lmp.commands_string(f"units si\ndimension {dim}\nboundary f f {'p' if dim == 2 else 'f'}\n"
                            f"atom_style sphere\natom_modify map array\nread_data {path}\n"
                            f"write_dump all custom {tmp_path / 'p.dump'} id type x y z radius modify sort id format float %.17g\n"
                            f"write_data {tmp_path / 'w.data'}\n")
        n = lmp.get_natoms()
    finally:
        lmp.close()
    assert n == p.n
    q = load_packing(tmp_path / "p.dump")
    assert q.dim == dim and _same(q.radii, p.radii) and _same(q.box, p.box)
    assert np.allclose(q.positions, p.positions, rtol=0, atol=1e-12)
    w = load_packing(tmp_path / "w.data")  # LAMMPS's own data file: image flags, its header
    assert w.dim == dim and _same(w.positions, p.positions) and _same(w.radii, p.radii) and _same(w.box, p.box)
    assert _same(w.velocities, p.velocities)
