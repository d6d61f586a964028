"""Property: whatever a user types, every command answers with exit status 0, 2 or 3, never a
Python traceback, and a refused command (exit 2) leaves no file behind.

One allowance, for ``pack`` and ``calibrate``: a valid request that the physics cannot meet (a
compaction that does not reach ``--stress 1`` Pa against Kn = 1e8 N/m within its step budget:
the steps needed grow like Kn / stress; a target E = 1 Pa at 0.1 MPa, where no contact is held)
is a run that started and failed: exit 1 with one ``run failed`` line and no file written. That
is an honest answer, not an input the checks missed.

Random option values are drawn from the values that break programs (NaN, inf, signs, zero,
huge and tiny numbers, words, empty strings, lists) mixed with valid ones, and random bytes (and
almost-valid text) stand in for packing files. Structured strategies start from a valid file of
each format (text, YADE, PFC CSV, LAMMPS data and dump, .npz) and break it the way files break:
lines deleted, duplicated, swapped or cut short, fields dropped, duplicated or replaced by a
nasty token; for the .npz, arrays dropped or replaced by arrays of the wrong type, shape or
values, and bytes of the zip corrupted or cut. Commands run in-process through
``calib.cli.main.main``, so an escaping exception fails the test with its traceback.
"""

import contextlib
import io
import os
import shutil
import tempfile

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from calib.cli.main import main

NASTY = ["nan", "inf", "-inf", "0", "-1", "-1e7", "1e400", "1e-300", "abc", "", "1,2", "-0", "0x10",
         "1e1000000", "  ", "1;2", "None"]
NUMBER = st.one_of(st.sampled_from(NASTY), st.floats(allow_nan=True, allow_infinity=True).map(repr),
                   st.integers(-10**12, 10**12).map(str))

_PACKING = {}


def _packing_file(folder: str) -> str:
    """A small valid packing (made once, copied into each example's folder)."""
    if "path" not in _PACKING:
        from simulators.io import write_npz
        from simulators.packing import Material
        from simulators.registry import get_simulator
        from simulators.spec import PackingSpec, RadiusSpec

        spec = PackingSpec(dim=2, n=60, radius=RadiusSpec("mono", 0.1), seed=2, stress=1e5,
                           material=Material(kn=1e7, ks=5e6, friction=0.1))
        d = tempfile.mkdtemp(prefix="stiffcal-fuzz-")
        _PACKING["path"] = os.path.join(d, "p.npz")
        write_npz(get_simulator("numba").make_packing(spec), _PACKING["path"])
    dst = os.path.join(folder, "given.npz")
    shutil.copy(_PACKING["path"], dst)
    return dst


def _run(argv: list[str], folder: str, run_may_fail: bool = False) -> tuple[int, str]:
    before = set(os.listdir(folder))
    err = io.StringIO()
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                rc = main(argv)
            except SystemExit as exc:  # argparse
                rc = int(exc.code or 0)
    finally:
        os.chdir(cwd)
    text = err.getvalue()
    if run_may_fail and rc == 1:
        assert "run failed" in text and text.strip().count("\n") == 0, (argv, text)
    else:
        assert rc in (0, 2, 3), (argv, rc, text)
    assert "Traceback" not in text, (argv, text)
    if rc in (1, 2):
        assert set(os.listdir(folder)) == before, (argv, sorted(set(os.listdir(folder)) - before))
    return rc, text


def _opts(draw_pairs):
    out = []
    for name, value in draw_pairs:
        if value is not None:
            out += [name, value]
    return out


# derandomize: the same examples on every run, so a CI failure reproduces
FUZZ = settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=12, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
FILES = settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(["--kn", "--ks", "--radius", "--contact-density", "--dim"]),
                          st.one_of(st.none(), NUMBER)), max_size=6),
       st.sampled_from(["predict", "invert"]))
def test_formula_commands_never_trace_back(pairs, cmd):
    folder = tempfile.mkdtemp(prefix="stiffcal-fuzz-")
    base = (["--dim", "2", "--kn", "1e8", "--ks", "5e7", "--radius", "0.1", "--contact-density", "50"]
            if cmd == "predict" else ["--dim", "2", "--E", "1e7", "--nu", "0.2", "--radius", "0.1",
                                      "--contact-density", "50"])
    _run([cmd, *base, *_opts(pairs), "--json"], folder)


@SLOW
@given(st.lists(st.tuples(st.sampled_from(["--n", "--radius", "--friction", "--stress", "--kn", "--ks",
                                           "--seed", "--porosity", "--rmax", "--psd", "--damping"]),
                          st.one_of(st.none(), NUMBER)), min_size=1, max_size=4))
def test_pack_never_traces_back(pairs):
    folder = tempfile.mkdtemp(prefix="stiffcal-fuzz-")
    # small valid defaults so that a draw the checks accept still compacts in about a second
    _run(["pack", "--n", "30", *_opts(pairs), "--max-steps", "400000", "-o", "out.npz", "--json"], folder,
         run_may_fail=True)


@FUZZ
@given(st.one_of(st.binary(max_size=400),
                 st.lists(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=1,
                                   max_size=5), max_size=8).map(
                     lambda rows: "\n".join(" ".join(repr(v) for v in r) for r in rows).encode()),
                 st.sampled_from([b"#format x_y_z_r\n0 0 0 1\n", b"ITEM: TIMESTEP\n0\n", b"PK\x03\x04junk",
                                  b"x,y,radius\n0,0,1\n", b"LAMMPS data\n\n2 atoms\n"])),
       st.sampled_from(["test", "calibrate"]), st.one_of(st.none(), NUMBER))
def test_broken_packing_files_are_refused_in_one_line(data, cmd, box):
    folder = tempfile.mkdtemp(prefix="stiffcal-fuzz-")
    with open(os.path.join(folder, "bad.pk"), "wb") as fh:
        fh.write(data)
    extra = ["--box", box] if box is not None else []
    if cmd == "test":
        argv = ["test", "--packing", "bad.pk", "--kn", "1e7", "--ks", "5e6", "--stress", "1e5",
                "--simulator", "linear", *extra, "--json"]
    else:
        argv = ["calibrate", "--packing", "bad.pk", "--simulator", "linear", "--E", "1e7", "--nu", "0.2",
                "--stress", "1e5", *extra, "-o", "run", "--json"]
    rc, text = _run(argv, folder)
    if rc == 2:
        assert text.strip().count("\n") == 0, text  # one line


@SLOW
@given(st.lists(st.tuples(st.sampled_from(["--E", "--nu", "--tol", "--max-evals", "--strain", "--friction",
                                           "--seed", "--beta1", "--beta2", "--convention"]),
                          st.one_of(st.none(), NUMBER)), min_size=1, max_size=4))
def test_calibrate_options_never_trace_back(pairs):
    folder = tempfile.mkdtemp(prefix="stiffcal-fuzz-")
    given_pk = _packing_file(folder)
    _run(["calibrate", "--simulator", "linear", "--packing", os.path.basename(given_pk), "--E", "3e6",
          "--nu", "0.2", *_opts(pairs), "-o", "run", "--json"], folder, run_may_fail=True)


def test_the_fuzz_packing_is_a_real_one():
    """The valid baseline of the fuzz tests does run (so the properties test refusals, not a broken base)."""
    folder = tempfile.mkdtemp(prefix="stiffcal-fuzz-")
    _packing_file(folder)
    rc, _ = _run(["test", "--packing", "given.npz", "--kn", "1e7", "--ks", "5e6", "--simulator", "linear",
                  "--json"], folder)
    assert rc == 0


# ----------------------------------------------------------------------------- structured files
#: Tokens a corrupted field becomes (on top of NASTY): header words, separators, huge and
#: negative counts, numbers just outside a range.
FIELD_TOKENS = NASTY + ["1e300", "-0.5", "2", "1e-320", "-5", "100000000000", "ITEM:", "#", ",", "atoms",
                        "xlo", "Atoms", "0.5 0.5", "\t"]

_LINE = st.one_of(st.integers(0, 14), st.integers(0, 10**6))  # headers are at the top
LINE_OPS = st.lists(st.one_of(
    st.tuples(st.just("delete"), _LINE),
    st.tuples(st.just("duplicate"), _LINE),
    st.tuples(st.just("swap"), _LINE, _LINE),
    st.tuples(st.just("truncate"), st.integers(0, 10**6)),
    st.tuples(st.just("field"), _LINE, st.integers(0, 8), st.sampled_from(FIELD_TOKENS)),
    st.tuples(st.just("drop_field"), _LINE, st.integers(0, 8)),
    st.tuples(st.just("dup_field"), _LINE, st.integers(0, 8)),
), min_size=1, max_size=4)


def _text_files():
    """One valid file of each text format, from the fuzz packing: ``{format: (bytes, extra args)}``."""
    if "text" not in _PACKING:
        from simulators.io import load_packing, write_lammps_data, write_text_packing

        folder = tempfile.mkdtemp(prefix="stiffcal-fuzz-")
        p = load_packing(_packing_file(folder))
        x, r, b = p.positions.tolist(), p.radii.tolist(), p.box.reshape(-1).tolist()  # floats repr exactly
        rows = range(p.n)
        box3 = ",".join(f"{v:.17g}" for v in [*b, 0.0, 1.0])
        box2 = ",".join(f"{v:.17g}" for v in b)
        dump = ("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n%d\nITEM: BOX BOUNDS ff ff pp\n%r %r\n%r %r\n-0.5 0.5\n"
                "ITEM: ATOMS id type x y z radius\n" % (p.n, *b)
                + "".join(f"{k + 1} 1 {x[k][0]!r} {x[k][1]!r} 0 {r[k]!r}\n" for k in rows))
        yade = "#format x_y_z_r\n" + "".join(f"{x[k][0]!r} {x[k][1]!r} 0.5 {r[k]!r}\n" for k in rows)
        pfc = "id,x,y,radius\n" + "".join(f"{k + 1},{x[k][0]!r},{x[k][1]!r},{r[k]!r}\n" for k in rows)
        write_text_packing(p, os.path.join(folder, "p.txt"))
        write_lammps_data(p, os.path.join(folder, "p.data"))
        with open(os.path.join(folder, "p.txt"), "rb") as fh:
            text = fh.read()
        with open(os.path.join(folder, "p.data"), "rb") as fh:
            data = fh.read()
        _PACKING["text"] = {"text": (text, []), "lammps-data": (data, []), "lammps-dump": (dump.encode(), []),
                            "yade": (yade.encode(), [f"--box={box3}"]), "pfc-csv": (pfc.encode(), [f"--box={box2}"])}
    return _PACKING["text"]


def _break_lines(data: bytes, ops) -> bytes:
    """``data`` with each line operation of :data:`LINE_OPS` applied in turn."""
    lines = data.decode("utf-8", "replace").split("\n")
    for op in ops:
        if not lines:
            break
        k = op[1] % len(lines) if op[0] != "truncate" else 0
        if op[0] == "delete":
            del lines[k]
        elif op[0] == "duplicate":
            lines.insert(k, lines[k])
        elif op[0] == "swap":
            m = op[2] % len(lines)
            lines[k], lines[m] = lines[m], lines[k]
        elif op[0] == "truncate":
            text = "\n".join(lines)
            lines = text[: op[1] % (len(text) + 1)].split("\n")
        else:
            sep = "," if "," in lines[k] else " "
            fields = lines[k].split(sep)
            j = op[2] % max(len(fields), 1)
            if op[0] == "field":
                fields[j:j + 1] = [op[3]]
            elif op[0] == "drop_field":
                del fields[j:j + 1]
            else:
                fields.insert(j, fields[j] if fields else "")
            lines[k] = sep.join(fields)
    return "\n".join(lines).encode()


@FILES
@given(st.sampled_from(["text", "lammps-data", "lammps-dump", "yade", "pfc-csv"]), LINE_OPS)
def test_broken_text_files_of_every_format_are_refused_in_one_line(fmt, ops):
    data, extra = _text_files()[fmt]
    folder = tempfile.mkdtemp(prefix="stiffcal-fuzz-")
    with open(os.path.join(folder, "bad.pk"), "wb") as fh:
        fh.write(_break_lines(data, ops))
    rc, text = _run(["pack", "--from", "bad.pk", "--stress", "1e5", *extra, "-o", "out.npz", "--json"], folder)
    if rc == 2:
        assert text.strip().count("\n") == 0, text


def test_the_structured_text_files_are_valid_before_they_are_broken():
    """Each unbroken file converts (so the property tests breakage, not a broken start)."""
    for fmt, (data, extra) in _text_files().items():
        folder = tempfile.mkdtemp(prefix="stiffcal-fuzz-")
        with open(os.path.join(folder, "ok.pk"), "wb") as fh:
            fh.write(data)
        rc, text = _run(["pack", "--from", "ok.pk", "--stress", "1e5", *extra, "-o", "out.npz", "--json"], folder)
        assert rc == 0 and os.path.exists(os.path.join(folder, "out.npz")), (fmt, text)


def _bad_arrays(key_shape):
    """Arrays that break a .npz member: wrong dtype, shape, values."""
    shape = key_shape
    return st.sampled_from([
        np.array("abc"), np.array(5.0), np.zeros((0,)), np.array([[1, 2], [3, 4]]), np.array(["a"] * 6),
        np.full(shape, np.nan), np.full(shape, np.inf), np.full(shape, -1.0), np.full(shape, 1e300),
        np.zeros(shape, complex), np.zeros(shape, bool), np.zeros(shape[::-1]), np.zeros((3,) + shape),
        np.zeros(shape)[:1], np.array('{"a": [1, 2]}'), np.array("[1]"), np.array("{"), np.arange(12),
        np.array([[0, 10**9]]), np.array([[-100, 2]]),
    ])


NPZ_KEYS = ["positions", "radii", "box", "velocities", "spins", "contact_pairs", "contact_shear", "stress",
            "material", "meta", "format_version"]

NPZ_OPS = st.lists(st.one_of(
    st.tuples(st.just("drop"), st.sampled_from(NPZ_KEYS)),
    st.tuples(st.just("replace"), st.sampled_from(NPZ_KEYS), _bad_arrays((60, 2))),
    st.tuples(st.just("byte"), st.integers(0, 10**6), st.integers(0, 255)),
    st.tuples(st.just("cut"), st.integers(0, 10**6)),
), min_size=1, max_size=3)


def _break_npz(path: str, ops) -> bytes:
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    raw_ops = [op for op in ops if op[0] in ("byte", "cut")]
    for op in ops:
        if op[0] == "drop":
            arrays.pop(op[1], None)
        elif op[0] == "replace":
            arrays[op[1]] = op[2]
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    data = bytearray(buf.getvalue())
    for op in raw_ops:
        if op[0] == "byte" and data:
            data[op[1] % len(data)] = op[2]
        elif op[0] == "cut":
            data = data[: op[1] % (len(data) + 1)]
    return bytes(data)


@FILES
@given(NPZ_OPS, st.sampled_from(["pack", "test"]))
def test_broken_npz_packings_are_refused_in_one_line(ops, cmd):
    folder = tempfile.mkdtemp(prefix="stiffcal-fuzz-")
    given_pk = _packing_file(folder)
    with open(os.path.join(folder, "bad.npz"), "wb") as fh:
        fh.write(_break_npz(given_pk, ops))
    os.remove(given_pk)
    if cmd == "pack":
        argv = ["pack", "--from", "bad.npz", "--stress", "1e5", "-o", "out.npz", "--json"]
    else:
        argv = ["test", "--packing", "bad.npz", "--kn", "1e7", "--ks", "5e6", "--simulator", "linear", "--json"]
    rc, text = _run(argv, folder, run_may_fail=cmd == "test")
    if rc == 2:
        assert text.strip().count("\n") == 0, text
