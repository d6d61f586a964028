"""Hostile inputs to the simulator layer: files that are no files, malformed records, arrays that
disagree, degenerate geometry. Each is refused with one named error before any work; none hangs,
exhausts memory or escapes as a numpy / Python exception."""

import json
import os
import threading

import numpy as np
import pytest
from scipy.spatial import cKDTree

from simulators.contacts import coincident_centres, overlapping_pairs
from simulators.errors import PackingFileError, SetupError
from simulators.io import load_packing, packing_digest, write_npz
from simulators.packing import Material, Packing
from simulators.reading import read_bytes, read_text
from simulators.resources import check_pair_memory
from simulators.spec import TestParams


def _lattice(nx=4, ny=4, r=0.5, overlap=0.01):
    """Discs on a square lattice of spacing 2r - overlap, walls just touching (a valid packing)."""
    a = 2 * r - overlap
    x, y = np.meshgrid(np.arange(nx) * a, np.arange(ny) * a, indexing="ij")
    pos = np.column_stack([x.ravel(), y.ravel()]) + r
    box = np.array([[0.0, (nx - 1) * a + 2 * r], [0.0, (ny - 1) * a + 2 * r]])
    return Packing(positions=pos, radii=np.full(nx * ny, r), box=box, material=Material(kn=1e8, ks=5e7), stress=1e5)


# ----------------------------------------------------------------------------- not regular files
def _unblock_later(path):
    """If a reader wrongly blocks on the FIFO, open its write end after a while so the test ends
    (with a wrong message, hence a failure) instead of hanging."""
    def go():
        import time

        time.sleep(10)
        try:
            os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
        except OSError:
            pass  # nobody reading: the reader did not block
    threading.Thread(target=go, daemon=True).start()


def test_a_fifo_is_refused_at_once_by_every_reader(tmp_path):
    fifo = str(tmp_path / "pipe")
    os.mkfifo(fifo)
    _unblock_later(fifo)
    for read in (load_packing, packing_digest, lambda p: read_text(p, "config file")):
        with pytest.raises(SetupError, match=r"is a FIFO \(named pipe\), not a regular file"):
            read(fifo)


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom", "/dev/null"])
def test_devices_are_refused_not_read_until_memory_runs_out(device):
    import stat

    if not (os.path.exists(device) and stat.S_ISCHR(os.stat(device).st_mode)):
        pytest.skip(f"{device} is not a character device on this machine")
    with pytest.raises(PackingFileError, match="is a character device, not a regular file"):
        load_packing(device)


def test_reads_are_bounded_by_the_available_memory(tmp_path):
    f = tmp_path / "p.txt"
    f.write_text("0.1 0.1 0.1\n" * 10)
    assert read_bytes(f, "packing file") == f.read_bytes()
    # 120 bytes that a parser would blow up 1e18 times need more than any machine has
    with pytest.raises(SetupError, match="reading packing file .* needs about .* GiB of memory"):
        read_bytes(f, "packing file", expansion=1e18)


def test_paths_of_the_wrong_type_are_named(tmp_path):
    for bad in (5, None, b"p.npz", ["p.npz"], ""):
        with pytest.raises(PackingFileError, match="packing file"):
            load_packing(bad)


def test_text_that_is_not_utf8_is_refused_naming_utf16(tmp_path):
    f = tmp_path / "c.toml"
    f.write_bytes("E = 1e7\n".encode("utf-16"))
    with pytest.raises(SetupError, match=r"is not UTF-8 text \(it looks like UTF-16\)"):
        read_text(f, "config file")


# ----------------------------------------------------------------------------- malformed .npz
def _npz(path, packing, **over):
    m = packing.material
    d = dict(format_version=np.int64(1), positions=packing.positions, radii=packing.radii, box=packing.box,
             velocities=packing.velocities, spins=packing.spins, contact_pairs=packing.contact_pairs,
             contact_shear=packing.contact_shear, stress=np.float64(packing.stress),
             material=np.array([m.kn, m.ks, m.friction, m.density, m.damping, np.nan]), meta=np.array("{}"))
    d.update(over)
    with open(path, "wb") as fh:
        np.savez(fh, **d)
    return path


NPZ_BAD = {
    "meta a list": (dict(meta=np.array(json.dumps([1, 2]))), "'meta' must be a JSON object, got list"),
    "meta an int": (dict(meta=np.array("5")), "'meta' must be a JSON object, got int"),
    "meta an array": (dict(meta=np.arange(3)), "'meta' must be JSON text"),
    "meta nested too deep": (dict(meta=np.array("[" * 100000)), r"'meta' is not valid JSON \(RecursionError"),
    "material strings": (dict(material=np.array(list("abcdef"))), "material must hold real numbers, got text"),
    "material 3 values": (dict(material=np.ones(3)), "'material' has 3 values; expected 6"),
    "stress an array": (dict(stress=np.arange(4.0)), "'stress' holds 4 values; expected one number"),
    "stress text": (dict(stress=np.array("abc")), "stress must hold real numbers, got text"),
    "velocities rows": (dict(velocities=np.zeros((5, 2))), r"velocities must have shape \(16, 2\), got \(5, 2\)"),
    "velocities NaN": (dict(velocities=np.full((16, 2), np.nan)), "velocities contain NaN"),
    "spins 3D in 2D": (dict(spins=np.zeros((16, 3))), r"spins must have shape \(16, 1\), got \(16, 3\)"),
    "box 3 numbers": (dict(box=np.zeros(3)), r"box must have shape \(2, 2\), got \(3,\)"),
    "pairs out of range": (dict(contact_pairs=np.array([[0, 999]]), contact_shear=np.zeros((1, 2))),
                           r"contact_pairs row 0 = \(0, 999\) names no contact of 16 particles"),
    "pairs a wall too far": (dict(contact_pairs=np.array([[0, -5]]), contact_shear=np.zeros((1, 2))),
                             r"contact_pairs row 0 = \(0, -5\)"),
    "pairs not integers": (dict(contact_pairs=np.array([[0.5, 1.0]]), contact_shear=np.zeros((1, 2))),
                           "contact_pairs must hold integers"),
    "shear rows": (dict(contact_pairs=np.array([[0, 1]]), contact_shear=np.zeros((3, 2))),
                   r"contact_shear must have shape \(1, 2\), got \(3, 2\)"),
    "positions text": (dict(positions=np.array([["a", "b"]] * 16)), "positions must hold real numbers, got text"),
    "positions complex": (dict(positions=np.ones((16, 2)) * 1j), "positions must hold real numbers, got complex"),
    "positions 3-d": (dict(positions=np.zeros((16, 2, 2))), r"positions must have shape \(N, dim\)"),
    "duplicate centres": (dict(radii=np.full(16, 0.5), positions=np.full((16, 2), 1.0)), "have the same centre"),
}


@pytest.mark.parametrize("case", sorted(NPZ_BAD))
def test_malformed_npz_records_name_the_array(tmp_path, case):
    over, message = NPZ_BAD[case]
    f = _npz(tmp_path / "p.npz", _lattice(), **over)
    with pytest.raises(PackingFileError, match=message) as err:
        load_packing(f)
    assert "\n" not in str(err.value)


def test_a_zip_bomb_is_refused_before_it_is_inflated(tmp_path, monkeypatch):
    f = tmp_path / "p.npz"
    write_npz(_lattice(), f)
    import simulators.resources as res

    inflated = sum(i.file_size for i in __import__("zipfile").ZipFile(f).infolist())
    monkeypatch.setattr(res, "available_memory", lambda: 2.0 * inflated)  # less than 3x the members
    with pytest.raises(PackingFileError, match="uncompressed.*needs about"):
        load_packing(f)
    monkeypatch.setattr(res, "available_memory", lambda: 4.0 * inflated)
    assert load_packing(f).n == 16


# ----------------------------------------------------------------------------- Packing arrays
PACKING_BAD = {
    "velocities": (dict(velocities=np.zeros((3, 2))), r"velocities must have shape \(16, 2\)"),
    "velocities transposed": (dict(velocities=np.zeros((2, 16))), r"velocities must have shape \(16, 2\)"),
    "box": (dict(box=[0, 1, 2]), r"box must have shape \(2, 2\)"),
    "box NaN": (dict(box=[[0, np.nan], [0, 1]]), "box contain NaN"),
    "spins": (dict(spins=np.zeros((16, 3))), r"spins must have shape \(16, 1\)"),
    "shear": (dict(contact_pairs=[[0, 1]], contact_shear=np.zeros((2, 2))), r"contact_shear must have shape \(1, 2\)"),
    "string positions": (dict(positions=[["a", "b"]] * 16), "positions must hold real numbers"),
    "ragged positions": (dict(positions=[[1, 2], [3]]), "positions must be an array of numbers"),
    "radii rows": (dict(radii=np.ones(3)), r"radii must have shape \(16,\)"),
    "bool radii": (dict(radii=np.ones(16, bool)), "radii must hold real numbers, got booleans"),
    "material": (dict(material="steel"), "material must be a Material, got str"),
    "meta": (dict(meta=[1]), "meta must be a dict, got list"),
    "stress": (dict(stress="1e5"), "stress must be a number, got str"),
    "stress array": (dict(stress=np.array([1.0, 2.0])), "stress must be a number, got ndarray"),
}


@pytest.mark.parametrize("case", sorted(PACKING_BAD))
def test_packing_arrays_that_disagree_raise_setup_error_naming_them(case):
    over, message = PACKING_BAD[case]
    with pytest.raises(SetupError, match=message):
        _lattice().replace(**over)


def test_packing_keeps_valid_inputs_and_numpy_scalars():
    p = _lattice().replace(stress=np.float32(2e5), spins=np.zeros(16), box=[0, 3.97, 0, 3.97])
    assert p.stress == pytest.approx(2e5) and type(p.stress) is float
    assert p.spins.shape == (16, 1) and p.box.shape == (2, 2)
    m = Material(kn=np.int64(600), ks=np.float32(300.0))
    assert type(m.kn) is float and m.kn == 600.0


@pytest.mark.parametrize("bad", ["1e8", None, True, [1e8], {}, np.array([1.0, 2.0]), 1j])
def test_material_numbers_must_be_numbers(bad):
    with pytest.raises(SetupError, match="kn must be a number"):
        Material(kn=bad, ks=1.0)


# ----------------------------------------------------------------------------- degenerate geometry
def test_a_million_identical_points_are_found_without_a_pair_search():
    x = np.full((10**6, 2), 0.5)
    r = np.full(10**6, 0.1)
    assert coincident_centres(x, r) == (0, 1, 0.0)
    # the pair search itself refuses before listing the 5e11 pairs (96 B each: 48 TB)
    with pytest.raises(SetupError, match=r"the overlap search: 499999500000 neighbour pairs among 1000000 particles"):
        overlapping_pairs(x, r)


def test_a_nearly_coincident_cloud_is_refused_by_the_pair_count():
    rng = np.random.default_rng(1)
    x = 0.5 + 1e-12 * rng.normal(size=(10**6, 2))
    tree = cKDTree(x)
    with pytest.raises(SetupError, match="neighbour pairs among 1000000 particles"):
        check_pair_memory(tree, 0.2, "the overlap search")
    # the count is exact: 4 points, pairs within 1.5 of a unit square's corners = 4 sides + 2 diagonals
    sq = cKDTree(np.array([[0.0, 0], [1, 0], [0, 1], [1, 1]]))
    assert check_pair_memory(sq, 1.5, "square") == 6 and check_pair_memory(sq, 1.1, "square") == 4


def test_duplicate_lines_in_a_text_file_name_both_lines(tmp_path):
    f = tmp_path / "p.txt"
    f.write_text("# box 0 1 0 1\n0.2 0.2 0.1\n0.5 0.2 0.1\n0.35 0.4 0.1\n0.5 0.2 0.1\n")
    with pytest.raises(PackingFileError, match=r"line 3: particles 1 and 3 \(line 5\) have the same centre"):
        load_packing(f, stress=1e5)


def test_1000_coincident_points_are_no_packing_and_not_a_zero_division(tmp_path):
    f = tmp_path / "p.txt"
    f.write_text("# box 0 1 0 1\n" + "0.5 0.5 0.05\n" * 1000)
    with pytest.raises(PackingFileError, match="have the same centre"):
        load_packing(f, stress=1e5)


def test_the_coincidence_threshold_is_a_millionth_of_the_radius():
    p = _lattice()  # radii 0.5 m: coincident below 5e-7 m
    x = p.positions.copy()
    x[1] = x[0] + 1e-6  # 1.41e-6 m apart: a huge overlap, but a contact normal
    assert coincident_centres(x, p.radii) is None
    x[1] = x[0] + 2e-7  # 2.83e-7 m apart
    assert coincident_centres(x, p.radii) == (0, 1, pytest.approx(np.sqrt(2) * 2e-7))


@pytest.mark.parametrize("text, message", [
    ("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n-5\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\n"
     "ITEM: ATOMS id x y z radius\n1 0.5 0.5 0.5 0.1\n", r"line 4: expected the number of atoms \(an integer >= 0\), got '-5'"),
    ("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2.5\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\n"
     "ITEM: ATOMS id x y z radius\n1 0.5 0.5 0.5 0.1\n", "line 4: expected the number of atoms"),
    ("t\n\n-5 atoms\n0 1 xlo xhi\n0 1 ylo yhi\n\nAtoms # sphere\n\n1 1 0.2 1 0.1 0.1 0\n",
     r"line 3: expected an integer count 'N atoms' \(N >= 0\), got '-5 atoms'"),
])
def test_negative_atom_counts_name_the_line(tmp_path, text, message):
    f = tmp_path / "p.lmp"
    f.write_text(text)
    with pytest.raises(PackingFileError, match=message):
        load_packing(f, box=[0, 1, 0, 1, 0, 1], stress=1e5)


# ----------------------------------------------------------------------------- before a test runs
def test_the_linear_engine_refuses_zero_confining_stress_before_any_work():
    from simulators.registry import get_simulator

    sim = get_simulator("linear")
    p = _lattice()
    with pytest.raises(SetupError, match="the linear engine needs a confining stress in"):
        sim.run_tests(p, ["constant_stress"], TestParams(kn=1e8, ks=5e7, stress=0.0))
    with pytest.raises(SetupError, match="the packing's own stress is 0"):
        sim.run_tests(p.replace(stress=0.0), ["constant_stress"], TestParams(kn=1e8, ks=5e7))


def test_coincident_centres_are_refused_before_an_engine_sees_them():
    from simulators.registry import get_simulator

    p = _lattice()
    x = p.positions.copy()
    x[5] = x[6]
    with pytest.raises(SetupError, match="particles 5 and 6 have the same centre"):
        get_simulator("linear").run_tests(p.replace(positions=x), ["constant_stress"], TestParams(kn=1e8, ks=5e7))


def test_an_engine_refuses_a_packing_whose_contact_search_would_not_fit_in_memory():
    """A 1000 x 1000 grid of centres 2e-4 m apart (none coincident) with radius 0.5 m: every pair
    is a neighbour (5e11 pairs, 48 TB); refused before any engine lists them."""
    from simulators.registry import get_simulator

    n = 10**6
    g = 0.9 + 2e-4 * np.arange(1000)
    x = np.column_stack([np.repeat(g, 1000), np.tile(g, 1000)])
    p = Packing(positions=x, radii=np.full(n, 0.5), box=[[0, 2], [0, 2]], material=Material(kn=1e8, ks=5e7),
                stress=1e5)
    with pytest.raises(SetupError, match="the contact search: 499999500000 neighbour pairs among 1000000 particles"):
        get_simulator("numba").run_tests(p, ["constant_stress"], TestParams(kn=1e8, ks=5e7))
