"""Hostile inputs to the calibration layer: TOML configs, run-directory records and Python API
arguments of the wrong type are refused with a named error (CalibError, SetupError,
RunDirectoryError), one line naming the key or argument, before any work."""

import json
import os

import numpy as np
import pytest

from calib import api
from calib.errors import CalibError, RunDirectoryError
from calib.records import checked_result, read_json_object, stored_fields, stored_settings
from calib.settings import Settings, load_config
from simulators.errors import SetupError
from simulators.io import write_npz
from simulators.packing import Material, Packing

NAMED = (CalibError, SetupError)


def _lattice(nx=6, ny=6, r=0.1, overlap=0.002):
    a = 2 * r - overlap
    x, y = np.meshgrid(np.arange(nx) * a, np.arange(ny) * a, indexing="ij")
    pos = np.column_stack([x.ravel(), y.ravel()]) + r
    box = np.array([[0.0, (nx - 1) * a + 2 * r], [0.0, (ny - 1) * a + 2 * r]])
    return Packing(positions=pos, radii=np.full(nx * ny, r), box=box, material=Material(kn=1e8, ks=5e7), stress=1e5)


# ----------------------------------------------------------------------------- TOML
TOML_BAD = {
    "binary": (b"\x00\xff\xfe\x80garbage", r"is not UTF-8 text: byte 1"),
    "utf-16": ("E = 1e7\n".encode("utf-16"), r"is not UTF-8 text \(it looks like UTF-16\)"),
    "not toml": (b"E = = 1\n", "cannot be read as TOML"),
    "packing = 5": (b"packing = 5\n", "packing = 5 must be of type str | None, not int"),
    "workers many": (b'workers = "many"\n', "workers = 'many' must be an integer >= 1"),
    "workers bool": (b"workers = true\n", "workers = True must be an integer >= 1"),
    "case 5": (b"case = 5\n", "case = 5 must be a preset name"),
    "seeds mixed": (b'seeds = [1, "a"]\n', r"seeds = \[1, 'a'\] must be seeds like"),
    "n float": (b"n = 600.5\n", "n = 600.5 must be of type int, not float"),
    "E date": (b"E = 1979-05-27\n", "E = datetime.date.* must be of type float"),
    "E nan": (b"E = nan\n", "E = nan is not a number"),
    "options list": (b"options = [1]\n", "options = \\[1\\] must be of type dict"),
    "unknown": (b"material = 'steel'\n", "unknown settings: material"),
    "nested too deep": (b"a = " + b"[" * 100000, "cannot be read as TOML: maximum recursion depth"),
}


@pytest.mark.parametrize("case", sorted(TOML_BAD))
def test_bad_toml_configs_are_one_calib_error(tmp_path, case):
    data, message = TOML_BAD[case]
    f = tmp_path / "run.toml"
    f.write_bytes(data)
    with pytest.raises(CalibError, match=message) as err:
        load_config(str(f))
    assert "\n" not in str(err.value) and "run.toml" in str(err.value)


def test_a_good_toml_config_is_read(tmp_path):
    f = tmp_path / "run.toml"
    f.write_text('\ufeffcase = "default"\nE = 2e7\nn = 300\nseeds = "1-3"\nworkers = 2\noptions = {solver = "cg"}\n')
    assert load_config(str(f)) == {"case": "default", "E": 2e7, "n": 300, "seeds": "1-3", "workers": 2,
                                   "options": {"solver": "cg"}}


def test_a_fifo_config_is_refused(tmp_path):
    fifo = tmp_path / "run.toml"
    os.mkfifo(fifo)
    with pytest.raises(CalibError, match="is a FIFO"):
        load_config(str(fifo))


def test_numpy_numbers_are_valid_settings():
    s = Settings(n=np.int64(600), E=np.float32(1e7), seed=np.int32(3))
    assert (s.n, s.seed) == (600, 3) and type(s.n) is int and type(s.E) is float
    with pytest.raises(CalibError, match="n = True must be of type int"):
        Settings(n=True)


# ----------------------------------------------------------------------------- run-directory records
@pytest.mark.parametrize("text, message", [
    ("[1]", "holds a JSON array, not the object"),
    ("[]", "holds a JSON array"),
    ('"x"', "holds a JSON string"),
    ("null", "holds a JSON null"),
    ("{", "is not valid JSON"),
    ("[" * 100000, r"is not valid JSON \(RecursionError"),
])
def test_records_of_the_wrong_json_type(tmp_path, text, message):
    f = tmp_path / "result.json"
    f.write_text(text)
    with pytest.raises(RunDirectoryError, match=message):
        read_json_object(f, "result file")


@pytest.mark.parametrize("result, message", [
    ({}, "'x' must be an object"),
    ({"x": [1, 2]}, "'x' must be an object"),
    ({"x": {"kn": "abc", "ks": 1.0}}, r"x.kn = string \"abc\" must be a number in \(0, inf\)"),
    ({"x": {"kn": 1e8, "ks": None}}, r"x.ks = null must be a number in \[0, inf\)"),
    ({"x": {"kn": True, "ks": 1.0}}, "x.kn = boolean true"),
    ({"x": {"kn": -1.0, "ks": 1.0}}, "x.kn = number -1.0"),
    ({"x": {"kn": 1e8, "ks": 1.0}, "success": "yes"}, "'success' = string \"yes\" must be true or false"),
    ({"x": {"kn": 1e8, "ks": 1.0}, "warnings": [1]}, "'warnings' must be a list of objects"),
    ({"x": {"kn": 1e8, "ks": 1.0}, "convention": 5}, "'convention' = number 5 must be text"),
])
def test_result_fields_of_the_wrong_type_are_named(result, message):
    with pytest.raises(RunDirectoryError, match=message):
        checked_result(result, "run/result.json")


def test_stored_settings_name_the_bad_field():
    full = Settings().as_dict()
    assert stored_settings({"version": 2, "settings": full}, "c.json") == Settings()
    with pytest.raises(RunDirectoryError, match="c.json: dim = 'abc' must be of type int"):
        stored_settings({"version": 2, "settings": {**full, "dim": "abc"}}, "c.json")
    with pytest.raises(RunDirectoryError, match="c.json: 'settings' must be an object, got array"):
        stored_settings({"settings": [1]}, "c.json")
    with pytest.raises(RunDirectoryError, match="c.json holds a JSON array"):
        stored_settings([1], "c.json")
    with pytest.raises(RunDirectoryError, match="missing settings"):
        stored_settings({"version": 2, "settings": {"dim": 2}}, "c.json")
    assert stored_fields({"settings": {"dim": np.int64(3)}}, "c.json") == {"dim": 3}
    with pytest.raises(RunDirectoryError, match="friction = 'x' must be of type float"):
        stored_fields({"settings": {"friction": "x"}}, "c.json")


# ----------------------------------------------------------------------------- API arguments
@pytest.fixture(scope="module")
def lattice():
    return _lattice()


WRONG_NUMBERS = ["abc", None, [1e8], {}, {"kn": 1}, np.array([1e8, 2e8]), True, 1j, b"1e8"]


@pytest.mark.parametrize("bad", WRONG_NUMBERS, ids=repr)
def test_evaluate_refuses_stiffnesses_that_are_not_numbers(lattice, bad):
    for args in ((bad, 5e5), (1e8, bad)):
        with pytest.raises(SetupError, match=r"k[ns] must be a number"):
            api.evaluate(lattice, *args, "linear")


@pytest.mark.parametrize("call, message", [
    (lambda p: api.evaluate(5, 1e8, 5e7, "linear"), "packing .* must be a file path .* got int 5"),
    (lambda p: api.evaluate(p, 1e8, 5e7, 5), "simulator must be a name"),
    (lambda p: api.evaluate(p, 1e8, 5e7, "linear", material="steel"), "unknown settings: material"),
    (lambda p: api.evaluate(p, 1e8, 5e7, "linear", progress=5), "progress must be a function"),
    (lambda p: api.evaluate(p, 1e8, 5e7, "linear", case=5), "case must be a name"),
    (lambda p: api.evaluate(p, 1e8, 5e7, "linear", friction="x"), "friction = 'x' must be of type float"),
    (lambda p: api.evaluate(p, 1e8, 5e7, "linear", dim="abc"), "dim = 'abc' must be of type int"),
    (lambda p: api.calibrate(simulator="linear", packing="p.npz", out=5), "out must be a file path"),
    (lambda p: api.calibrate(simulator="linear", packing=5), "packing must be a file path"),
    (lambda p: api.calibrate(simulator="linear", packing="p.npz", probe="yes"), "probe must be True or False"),
    (lambda p: api.calibrate(simulator="linear", on_evaluation=[]), "on_evaluation must be a function"),
    (lambda p: api.calibrate_ensemble("1-2", "ens", workers="many"), "workers = 'many' must be an integer >= 1"),
    (lambda p: api.calibrate_ensemble("1-2", 5), "out must be a file path"),
    (lambda p: api.scan(5), "run_dir must be a file path"),
    (lambda p: api.scan("run", ratios="abc"), "ratios must hold real numbers"),
    (lambda p: api.scan("run", ratios=[1.0, 0.5, 2.0]), "ratios = .* must be at least 3 increasing"),
    (lambda p: api.scan("run", workers=0), "workers = 0 must be an integer >= 1"),
    (lambda p: api.grainlearning_callback(p, E="x", nu=0.2), "E must be a number"),
    (lambda p: api.grainlearning_callback(p, E=1e7, nu=0), "nu = 0 cannot scale"),
])
def test_api_arguments_of_the_wrong_type_are_named(lattice, call, message, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(NAMED, match=message):
        call(lattice)
    assert os.listdir(tmp_path) == []  # nothing written


def test_packing_arrays_that_disagree_through_the_api(lattice):
    with pytest.raises(SetupError, match=r"velocities must have shape \(36, 2\), got \(5,\)"):
        api.evaluate(lattice.replace(velocities=np.zeros(5)), 1e8, 5e7, "linear")


def test_a_numpy_integer_is_a_valid_integer(packing2d):
    s = api.settings(n=np.int64(600), seed=np.int64(2))
    assert s.n == 600 and s.seed == 2
    r = api.evaluate(packing2d, np.int64(10**8), np.float32(5e7), "linear")
    assert r.kn == 1e8 and r.ks == 5e7
    assert r.E == api.evaluate(packing2d, 1e8, 5e7, "linear").E  # the same numbers, however typed


def test_api_paths_may_be_pathlike(tmp_path, packing2d):
    f = tmp_path / "p.npz"
    write_npz(packing2d, f)
    r = api.evaluate(f, 1e8, 5e7, "linear")
    assert r.E == pytest.approx(api.evaluate(packing2d, 1e8, 5e7, "linear").E, rel=1e-12)


def test_the_records_roundtrip_a_real_result_json(tmp_path):
    res = {"x": {"kn": 1e8, "ks": 4e7}, "success": True, "warnings": [{"code": "a", "message": "m"}]}
    (tmp_path / "result.json").write_text(json.dumps(res))
    assert checked_result(read_json_object(tmp_path / "result.json", "result file"), "r") == res


@pytest.mark.parametrize("text, message", [
    ("[1]", "holds a JSON array"),
    ("{", "is not valid JSON"),
    ('{"settings": [], "seeds": [1, 2]}', "holds no 'settings' object and 'seeds'"),
    ('{"settings": {"dim": "abc"}, "seeds": [1, 2]}', "cannot read the ensemble config"),
])
def test_ensemble_configs_of_the_wrong_type(tmp_path, text, message):
    from calib.ensemble import CONFIG_FILE, read_config

    (tmp_path / CONFIG_FILE).write_text(text)
    with pytest.raises(RunDirectoryError, match=message):
        read_config(tmp_path)


def test_an_ensemble_config_that_is_a_fifo_is_refused(tmp_path):
    from calib.ensemble import CONFIG_FILE, read_config

    os.mkfifo(tmp_path / CONFIG_FILE)
    with pytest.raises(RunDirectoryError, match="is a FIFO"):
        read_config(tmp_path)
