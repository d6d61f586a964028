"""The uncertainty options of `stiffcal calibrate` as a user runs them: --seeds (and the TOML key),
--resume of an ensemble, --target-sd, --sensitivity probe; refusals are one line and exit 2."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from simulators.io import write_npz

ROOT = Path(__file__).resolve().parents[2]


def _stiffcal(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "calib.cli.main", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=900)


def test_ensemble_from_a_toml_file_and_its_resume(tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text('case = "default"\nn = 150\nseeds = "1-2"\n')
    out = tmp_path / "ens"
    first = _stiffcal("calibrate", "--config", str(cfg), "-o", str(out), "--json", "--quiet",
                      "--target-sd", "5e5,0.01")
    assert first.returncode == 0, first.stderr
    d = json.loads(first.stdout)
    assert d["seeds"] == [1, 2] and d["success"] and d["material"]["success"]
    assert set(d["statistics"]["kn"]) >= {"mean", "sd", "ci95", "pi95", "material_ci95"}
    assert d["target_intervals"]["kn"]["sd"] > 0
    for f in ("ensemble.json", "ensemble_config.json", "ensemble.png", "seed-1/result.json", "seed-2/packing.npz",
              "ensemble/seed-1/history.csv"):
        assert (out / f).exists(), f
    again = _stiffcal("calibrate", "--resume", str(out), "--json", "--quiet")
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["material"] == d["material"]
    text = _stiffcal("calibrate", "--resume", str(out), "--quiet")
    assert "95% CI of the mean" in text.stdout and "material (the stiffnesses" in text.stdout


@pytest.mark.parametrize("args, says", [
    (["--seeds", "1-3", "--seed", "2"], "contradict"),
    (["--workers", "2"], "give --seeds too"),
    (["--seeds", "3"], "at least 2 seeds"),
    (["--seeds", "1-x"], "seeds"),
    (["--target-sd", "1e5"], "--target-sd"),
    (["--target-sd", "1e5,-0.1"], ">= 0"),
])
def test_bad_uncertainty_options_are_one_line_and_exit_2(tmp_path, args, says):
    r = _stiffcal("calibrate", *args, "-o", str(tmp_path / "x"), "--quiet")
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert says in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()


def test_seeds_refuse_a_packing_file(tmp_path, packing2d):
    f = tmp_path / "p.npz"
    write_npz(packing2d, f)
    r = _stiffcal("calibrate", "--simulator", "linear", "--packing", str(f), "--seeds", "1-2", "-o",
                  str(tmp_path / "x"), "--quiet")
    assert r.returncode == 2 and "packing" in r.stderr and not (tmp_path / "x").exists()


def test_target_sd_and_probe_on_a_single_run(tmp_path, packing2d):
    f = tmp_path / "p.npz"
    write_npz(packing2d, f)
    r = _stiffcal("calibrate", "--simulator", "linear", "--packing", str(f), "--E", "1e8", "--nu", "0.2",
                  "--option", "reequilibrate=false", "--sensitivity", "probe", "--target-sd", "5e6,0.01", "-o",
                  str(tmp_path / "r"), "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["sensitivity"]["available"] and "probe" in d["jacobian"]["source"]
    lo, hi = d["target_intervals"]["kn"]["ci95"]
    assert lo < d["x"]["kn"] < hi


def test_calibrate_scan_and_the_scan_command(tmp_path, packing2d):
    f = tmp_path / "p.npz"
    write_npz(packing2d, f)
    out = tmp_path / "r"
    r = _stiffcal("calibrate", "--simulator", "linear", "--packing", str(f), "--E", "1e8", "--nu", "0.2",
                  "--option", "reequilibrate=false", "--scan", "--scan-points", "6", "--scan-range", "0.1,30",
                  "-o", str(out), "--json", "--quiet")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    br = [b for b in d["scan"]["branches"] if b["converged"]]
    assert br and d["scan"]["returned"] is not None
    assert br[d["scan"]["returned"]]["ratio"] == pytest.approx(d["x"]["ks"] / d["x"]["kn"], rel=0.05)
    assert (out / "scan.json").exists() and (out / "scan.png").exists()
    stored = json.loads((out / "result.json").read_text())
    assert stored["scan"]["returned"] == d["scan"]["returned"]
    again = _stiffcal("scan", str(out), "--points", "4", "--range", "0.1,30")
    assert again.returncode == 0, again.stderr
    assert "<- the calibration's answer" in again.stdout
    bad = _stiffcal("scan", str(out), "--range", "5,1")
    assert bad.returncode == 2 and "--range" in bad.stderr
    nodir = _stiffcal("scan", str(tmp_path / "nothing"))
    assert nodir.returncode == 2 and "does not exist" in nodir.stderr
