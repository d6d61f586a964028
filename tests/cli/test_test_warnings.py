"""`stiffcal test` says where the physics is odd: a `warnings` list in --json and lines in the text."""

import json

import pytest

from calib.cli.main import main


@pytest.fixture(scope="module")
def packings(tmp_path_factory):
    d = tmp_path_factory.mktemp("warn")
    # soft: porosity -0.18 at Kn = 5e6; at 1e7 it is about 0 (-0.005, -0.001, -0.005 at seeds 1-3
    # here, -0.012 to +0.011 over seeds 1-5 in tests/simulators/test_diagnostics.py; AMD EPYC)
    for name, kn in (("soft", "5e6"), ("stiff", "1e8")):
        assert main(["pack", "--n", "100", "--seed", "3", "--kn", kn, "--ks", kn, "-o", str(d / f"{name}.npz"),
                     "--json"]) == 0
    return d


def _test(capsys, packing, *extra):
    rc = main(["test", "--packing", str(packing), "--simulator", "linear", "--strain", "1e-4", *extra])
    assert rc == 0
    return capsys.readouterr().out


def test_soft_packing_warns_in_json_and_text(packings, capsys):
    capsys.readouterr()
    obj = json.loads(_test(capsys, packings / "soft.npz", "--kn", "5e6", "--ks", "2.5e6", "--json"))
    assert obj["porosity"] < 0
    (w,) = obj["warnings"]
    assert w["code"] == "negative_porosity" and w["value"] == pytest.approx(obj["porosity"]) and w["test"] is None
    text = _test(capsys, packings / "soft.npz", "--kn", "5e6", "--ks", "2.5e6")
    assert "warning (negative_porosity): nominal porosity" in text


def test_low_friction_warns_of_sliding(packings, capsys):
    capsys.readouterr()
    obj = json.loads(_test(capsys, packings / "stiff.npz", "--kn", "1e8", "--ks", "5e7", "--friction", "0.02",
                           "--json"))
    assert {(w["code"], w["test"]) for w in obj["warnings"]} == {("sliding", "constant_stress"),
                                                                ("sliding", "fixed_lateral")}


def test_clean_test_has_no_warning(packings, capsys):
    capsys.readouterr()
    obj = json.loads(_test(capsys, packings / "stiff.npz", "--kn", "1e8", "--ks", "5e7", "--json"))
    assert obj["porosity"] > 0 and obj["warnings"] == []
    assert "warning" not in _test(capsys, packings / "stiff.npz", "--kn", "1e8", "--ks", "5e7")
