"""`stiffcal calibrate` as a user runs it: JSON shape, run directory, resume, refused targets."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from simulators.io import write_npz

ROOT = Path(__file__).resolve().parents[2]


def _stiffcal(*args):
    return subprocess.run([sys.executable, "-m", "calib.cli.main", *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=900)


def test_calibrate_json_and_run_directory(tmp_path, packing2d):
    f = tmp_path / "p.npz"
    write_npz(packing2d, f)
    out_dir = tmp_path / "run"
    # the exact linear engine on a real packing: a full run in seconds
    out = _stiffcal("calibrate", "--simulator", "linear", "--packing", str(f), "--dim", "2", "--E", "2e7",
                    "--nu", "0.15", "--convention", "intrinsic", "-o", str(out_dir), "--json", "--quiet")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert set(d) >= {"x", "success", "status", "message", "fun", "nfev", "nit", "history"}
    assert set(d["x"]) == {"kn", "ks"} and d["success"] is True and d["fun"] < 1e-4
    assert set(d["history"][0]) >= {"kn", "ks", "E", "nu", "error"}
    last = d["history"][-1]
    assert last["E"] == pytest.approx(2e7, rel=0.015) and last["nu"] == pytest.approx(0.15, rel=0.015)
    with open(out_dir / "history.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == d["nfev"] and float(rows[-1]["kn"]) == d["x"]["kn"]
    for name in ("result.json", "config.json", "convergence.png", "stress_strain.png", "curves.csv"):
        assert (out_dir / name).exists(), name
    # resuming a finished run repeats no evaluation and gives the same answer
    again = _stiffcal("calibrate", "--resume", str(out_dir), "--json", "--quiet")
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["x"] == d["x"]
    with open(out_dir / "history.csv") as fh:
        assert len(list(csv.DictReader(fh))) == d["nfev"]


@pytest.mark.parametrize("args, words", [
    (("--E", "-5", "--nu", "0.2"), "E = -5.0"),
    (("--E", "1e7", "--nu", "0.7"), "nu = 0.7"),
    (("--E", "1e7", "--nu", "0.2", "--beta1", "0.7", "--beta2", "0.7"), "beta1 + beta2"),
    (("--simulator", "nosuch"), "nosuch"),
    (("--case", "paper-9"), "paper-9"),
])
def test_refused_targets_are_one_line_exit_2(args, words, tmp_path):
    out = _stiffcal("calibrate", *args, "-o", str(tmp_path / "x"))
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert out.stderr.count("\n") == 1 and words in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "x").exists()  # refused before any work or file


def test_default_case_runs_clean_and_prints_a_short_report(tmp_path):
    """`stiffcal calibrate` (the README's first command): no warning, at most about 12 lines, the
    engine of every evaluation; the sensitivities only when asked (--verbose, --sensitivity)."""
    out_dir = tmp_path / "default"
    r = _stiffcal("calibrate", "-o", str(out_dir), "--quiet")
    assert r.returncode == 0, r.stderr
    assert "WARNING" not in r.stderr and "warning" not in r.stdout, (r.stdout, r.stderr)
    lines = r.stdout.strip().splitlines()
    assert len(lines) <= 12, r.stdout
    assert lines[0].split()[:2] == ["eval", "engine"]
    res = json.loads((out_dir / "result.json").read_text())
    assert res["success"] and res["warnings"] == [] and res["nfev"] <= 2
    table = lines[1:lines.index(next(x for x in lines if x.startswith("converged")))]
    judged = [x for x in table if x.split()[1] == "numba"]
    assert [int(x.split()[0]) for x in judged] == list(range(res["nfev"]))  # one row per judged evaluation
    assert any(x.split()[:2] == ["-", "linear"] and "searched" in x for x in table)  # the surrogate's stage
    assert not any("sensitivity" in x or "dKn/dE" in x for x in lines)
    assert any(x.startswith("answer: Kn = ") for x in lines) and lines[-1] == f"run directory: {out_dir}"

    more = _stiffcal("calibrate", "--resume", str(out_dir), "--verbose", "--quiet")
    assert more.returncode == 0, more.stderr
    rows = list(csv.DictReader(open(out_dir / "history.csv")))
    table = more.stdout.splitlines()[1:1 + len(rows)]
    assert [x.split()[1] for x in table] == [row["engine"] for row in rows]  # every row of both engines
    assert any(x.startswith("sensitivity at the answer") for x in more.stdout.splitlines())
    # the resumed run gives the same answer (every evaluation read back)
    assert json.loads((out_dir / "result.json").read_text())["x"] == res["x"]
    asked = _stiffcal("calibrate", "--resume", str(out_dir), "--sensitivity", "method", "--quiet")
    assert asked.returncode == 0 and "dKn/dE" in asked.stdout
