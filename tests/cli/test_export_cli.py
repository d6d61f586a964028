"""`stiffcal export`: a LAMMPS user's specimen calibrated and exported; refused runs exit 2."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from calib.cli.main import main
from simulators.io import write_packing

ROOT = Path(__file__).resolve().parents[2]


def _stiffcal(*args):
    return subprocess.run([sys.executable, "-m", "calib.cli.main", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT, timeout=900)


def test_import_calibrate_export_lammps_and_json(tmp_path, packing2d):
    (spec,) = write_packing(packing2d, tmp_path / "specimen.data", "lammps-data")
    out = _stiffcal("pack", "--from", spec, "--stress", "1e6", "-o", tmp_path / "specimen.npz", "--quiet")
    assert out.returncode == 0, out.stderr
    run = tmp_path / "run"
    out = _stiffcal("calibrate", "--simulator", "linear", "--packing", tmp_path / "specimen.npz", "--dim", "2",
                    "--E", "2e7", "--nu", "0.15", "-o", run, "--quiet", "--json")
    assert out.returncode == 0, out.stderr
    x = json.loads(out.stdout)["x"]
    out = _stiffcal("export", run, "--to", "lammps", "-o", tmp_path / "contact.lmp")
    assert out.returncode == 0 and out.stdout.startswith(f"wrote {tmp_path / 'contact.lmp'} (lammps)"), out.stderr
    text = (tmp_path / "contact.lmp").read_text()
    kn, ks = (float(v) for v in re.search(r"^pair_coeff \* \* hooke (\S+) 0\.0 tangential linear_history (\S+) ",
                                          text, re.M).groups())
    assert kn == pytest.approx(x["kn"], rel=1e-11) and ks == pytest.approx(x["ks"], rel=1e-11)
    assert "E = 20000000 Pa, nu = 0.15 (paper convention" in text and str(tmp_path / "specimen.npz") in text
    out = _stiffcal("export", run, "--to", "json", "--json")
    obj = json.loads(out.stdout)
    assert obj["to"] == "json" and json.loads(obj["text"])["kn"] == x["kn"] and obj["model"]["ks"] == x["ks"]


def _fake_run(tmp_path, success):
    d = tmp_path / "run"
    d.mkdir()
    from calib.settings import Settings

    (d / "config.json").write_text(json.dumps({"version": 3, "settings": Settings(dim=3, E=1e8, nu=0.25).as_dict()}))
    if success is not None:
        (d / "result.json").write_text(json.dumps({"x": {"kn": 1e7, "ks": 2e6}, "success": success, "status": 1,
                                                   "message": "evaluation budget exhausted"}))
    return d


@pytest.mark.parametrize("success, words", [(False, "did not converge (status 1: evaluation budget exhausted)"),
                                            (None, "has no result.json: the run has not finished")])
def test_unfinished_or_unconverged_run_exit_2(tmp_path, capsys, success, words):
    d = _fake_run(tmp_path, success)
    assert main(["export", str(d), "--to", "yade", "-o", str(tmp_path / "x.py")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and not (tmp_path / "x.py").exists()


def test_export_from_given_stiffnesses(capsys):
    assert main(["export", "--kn", "1e7", "--ks", "2.5e6", "--friction", "0.5", "--to", "liggghts"]) == 0
    text = capsys.readouterr().out
    assert "fix m1 all property/global kn peratomtypepair 2 10000000 10000000 10000000 10000000" in text
    assert "coefficientFriction peratomtypepair 2 0.5 0 0 0" in text and "${xlo}" in text
    assert main(["export", "--kn", "1e7", "--to", "pfc"]) == 2
    assert "--kn and --ks" in capsys.readouterr().err
    assert main(["export", "--kn", "-1e7", "--ks", "1", "--to", "pfc"]) == 2
    assert "kn = -10000000.0 is outside the valid range" in capsys.readouterr().err


def test_export_of_a_text_specimen_calibrated_with_box_has_its_walls_and_radius(tmp_path, packing2d):
    """A bare 'x y r' file holds no walls: the run has them from --box, and so must every export."""
    from simulators.io import write_text_packing

    spec = tmp_path / "bare.txt"
    write_text_packing(packing2d, spec)
    spec.write_text("".join(line for line in spec.read_text().splitlines(keepends=True) if not line.startswith("#")))
    box = packing2d.box.reshape(-1)
    run = tmp_path / "run"
    out = _stiffcal("calibrate", "--simulator", "linear", "--packing", spec, "--stress", "1e6",
                    f"--box={','.join(repr(float(v)) for v in box)}", "--E", "2e7", "--nu", "0.15", "-o", run, "--quiet")
    assert out.returncode == 0, out.stderr
    lmp = _stiffcal("export", run, "--to", "lammps").stdout
    assert "${xlo}" not in lmp and "variable xlo" not in lmp
    planes = re.findall(r"([xy])plane (\S+) (\S+)", lmp)
    got = {a: (float(lo), float(hi)) for a, lo, hi in planes}
    assert got["x"] == pytest.approx(tuple(box[:2]), rel=1e-10) and got["y"] == pytest.approx(tuple(box[2:]), rel=1e-10)
    yade = _stiffcal("export", run, "--to", "yade").stdout
    r = float(re.search(r"R_MEDIAN = (\S+)", yade).group(1))
    assert r == pytest.approx(float(np.median(packing2d.radii)), rel=1e-10)
