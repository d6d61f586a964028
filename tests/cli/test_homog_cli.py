"""``stiffcal derive | predict | invert``: JSON shapes, text, errors."""

import json

import pytest

from calib.cli.main import main
from homog import kinematic, static


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_predict_json_shape_and_values(capsys):
    rc, out, _ = run(capsys, "predict", "--dim", "3", "--kn", "1e8", "--ks", "5e7", "--radius", "0.25",
                     "--contact-density", "24", "--json")
    assert rc == 0
    obj = json.loads(out)
    assert out.count("\n") == 1
    E, nu = kinematic.elastic(1e8, 5e7, 0.25, 24, 3)
    assert obj["kinematic"]["E"] == pytest.approx(E) and obj["kinematic"]["nu"] == pytest.approx(nu)
    E, nu = static.elastic(1e8, 5e7, 0.25, 24, 3)
    assert obj["static"]["E"] == pytest.approx(E) and obj["static"]["nu"] == pytest.approx(nu)


def test_predict_2d_convention_and_coordination(capsys):
    rc, out, _ = run(capsys, "predict", "--dim", "2", "--kn", "1e8", "--ks", "2e7", "--radius", "0.1",
                     "--coordination", "4", "--porosity", "0.2", "--convention", "plane-strain", "--json")
    obj = json.loads(out)
    rho = 3.2 / (2 * 3.141592653589793 * 0.01)          # Eq. 34: (1 - phi) Nbar_c / (2 pi r^2)
    assert obj["contact_density"] == pytest.approx(rho)
    assert obj["kinematic"]["nu"] == pytest.approx(0.8 / 4)   # (Kn - Ks)/(4 Kn), plane strain
    assert obj["convention"] == "plane-strain"


def test_invert_json_and_text(capsys):
    args = ["invert", "--dim", "2", "--E", "1e7", "--nu", "0.2", "--radius", "0.1", "--packing-parameter",
            "0.34002", "--convention", "intrinsic"]
    rc, out, _ = run(capsys, *args, "--json")
    obj = json.loads(out)
    assert rc == 0 and set(obj["kinematic"]) >= {"kn", "ks"} and set(obj["static"]) >= {"kn", "ks"}
    assert obj["kinematic"]["kn"] == pytest.approx(13352500, rel=2e-5)   # Table 3 row 0
    rc, out, _ = run(capsys, *args)
    assert "Kn = 1.335255e+07" in out and "Ks/Kn = 0.333333" in out


def test_invert_out_of_range_is_one_line_exit_2(capsys):
    rc, out, err = run(capsys, "invert", "--dim", "3", "--E", "1e7", "--nu", "0.3", "--radius", "0.25",
                       "--contact-density", "24")
    assert rc == 2 and out == ""
    assert err.count("\n") == 1 and "nu = 0.3" in err and "0.25]" in err and "--solution static" in err
    rc, out, _ = run(capsys, "invert", "--dim", "3", "--E", "1e7", "--nu", "0.3", "--radius", "0.25",
                     "--contact-density", "24", "--solution", "static", "--json")
    assert rc == 0 and set(json.loads(out)) >= {"static"} and "kinematic" not in json.loads(out)


@pytest.mark.parametrize("argv,word", [
    (["predict", "--dim", "2", "--kn", "-1", "--ks", "1", "--radius", "0.1", "--contact-density", "3"], "kn"),
    (["predict", "--dim", "2", "--kn", "1", "--ks", "1", "--radius", "0.1"], "contact-density"),
    (["predict", "--dim", "2", "--kn", "1", "--ks", "1", "--radius", "0", "--contact-density", "3"], "radius"),
    (["invert", "--dim", "2", "--E", "nan", "--nu", "0.1", "--radius", "0.1", "--contact-density", "3"], "E"),
    (["invert", "--dim", "2", "--E", "1", "--nu", "0.1", "--radius", "0.1", "--coordination", "4"], "porosity"),
])
def test_user_errors(capsys, argv, word):
    rc, out, err = run(capsys, *argv)
    assert rc == 2 and err.count("\n") == 1 and word in err and "Traceback" not in err


@pytest.mark.parametrize("cmd", ["derive", "predict", "invert"])
def test_help_has_example(capsys, cmd):
    with pytest.raises(SystemExit):
        main([cmd, "--help"])
    out, _ = capsys.readouterr()
    assert "example:" in out and f"stiffcal {cmd}" in out


def test_derive_json_and_mismatch(capsys):
    rc, out, _ = run(capsys, "derive", "--json")
    obj = json.loads(out)
    rows = obj["equations"]
    assert {"eq", "dim", "quantity", "printed", "derived", "agree"} <= set(rows[0])
    bad = {(r["eq"], r["dim"]) for r in rows if not r["agree"]}
    assert bad == {("21", 2), ("22", 2), ("23", 2), ("29", 2)}
    assert all(r["agree"] for r in rows if r["dim"] == 3)
    rc, out, _ = run(capsys, "derive", "--dim", "2")
    assert "MISMATCH in 2D" in out and "c*(K_n - K_s)/2" in out and "c*(K_n + K_s)/2" in out
    rc, out, _ = run(capsys, "derive", "--dim", "3", "--latex")
    assert "MISMATCH" not in out and "\\frac" in out
