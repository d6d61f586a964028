"""`stiffcal calibrate` on a specimen made elsewhere: an imported text packing with --box, resumed
from another folder, and the contact model written for the user's code with --to."""

import json
import subprocess
import sys
from pathlib import Path

from simulators.io import write_text_packing

ROOT = Path(__file__).resolve().parents[2]


def _stiffcal(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "calib.cli.main", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=600)


def test_calibrate_an_imported_text_specimen_resume_elsewhere_and_export(tmp_path, packing2d):
    work = tmp_path / "w1"
    work.mkdir()
    spec = work / "specimen.txt"
    write_text_packing(packing2d, spec)
    text = spec.read_text().splitlines()
    body = "\n".join(line for line in text if not line.startswith("#"))  # a bare x y r file: no box
    spec.write_text(body + "\n")
    box = ",".join(f"{v:.17g}" for v in packing2d.box.reshape(-1))
    args = ("calibrate", "--simulator", "linear", "--packing", "specimen.txt", "--box", box, "--stress", "1e6",
            "--E", "2e7", "--nu", "0.15", "--convention", "intrinsic", "--json", "--quiet")
    first = _stiffcal(*args, "-o", str(tmp_path / "r"), "--to", "lammps", cwd=work)
    assert first.returncode == 0, first.stderr
    d = json.loads(first.stdout)
    assert d["success"] and d["fun"] < 1e-4
    assert d["history"][-1]["E"] == __import__("pytest").approx(2e7, rel=0.015)
    cfg = json.loads((tmp_path / "r" / "config.json").read_text())
    assert cfg["settings"]["packing"] == str(spec) and cfg["settings"]["box"] == [float(v) for v in box.split(",")]
    # the LAMMPS lines carry the calibrated stiffnesses
    lmp = (tmp_path / "r" / "contact_model.lammps").read_text()
    assert f"hooke {d['x']['kn']:.12g}" in lmp and f"linear_history {d['x']['ks']:.12g}" in lmp
    # resumed from another folder: same answer, nothing evaluated again
    (tmp_path / "r" / "result.json").unlink()
    other = tmp_path / "w2"
    other.mkdir()
    again = _stiffcal("calibrate", "--resume", str(tmp_path / "r"), "--json", "--quiet", cwd=other)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["x"] == d["x"]
    rows = (tmp_path / "r" / "history.csv").read_text().strip().splitlines()
    assert len(rows) - 1 == d["nfev"]


def test_a_packing_without_walls_and_without_box_is_one_line_and_nothing_written(tmp_path, packing2d):
    spec = tmp_path / "bare.txt"
    write_text_packing(packing2d, spec)
    spec.write_text("\n".join(line for line in spec.read_text().splitlines() if not line.startswith("#")) + "\n")
    out = _stiffcal("calibrate", "--simulator", "linear", "--packing", str(spec), "--stress", "1e6", "--E", "2e7",
                    "--nu", "0.15", "-o", str(tmp_path / "r"), "--quiet")
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "box" in out.stderr, out.stderr
    assert not (tmp_path / "r").exists()
