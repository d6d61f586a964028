"""`stiffcal calibrate --simulator lammps` converges on a small 2D packing (issue 13)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from simulators.io import write_npz

pytest.importorskip("lammps")

ROOT = Path(__file__).resolve().parents[3]


def test_calibrate_with_lammps_converges(tmp_path, packing2d):
    f = tmp_path / "p.npz"
    write_npz(packing2d, f)
    # a target near what LAMMPS gives this packing at Kn = 1.3e8, Ks = 4e7: reachable, and a few
    # evaluations from the analytical first guess
    out = subprocess.run(
        [sys.executable, "-m", "calib.cli.main", "calibrate", "--simulator", "lammps", "--surrogate", "none",
         "--option", "ranks=1", "--packing", str(f), "--dim", "2", "--E", "4.8e7", "--nu", "0.27",
         "-o", str(tmp_path / "run"), "--json", "--quiet"],
        capture_output=True, text=True, cwd=ROOT, timeout=900, check=False)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["success"] is True and d["fun"] < 1e-4
    last = d["history"][-1]  # L < 1e-4 leaves about 1% on each
    assert last["E"] == pytest.approx(4.8e7, rel=0.02) and last["nu"] == pytest.approx(0.27, rel=0.02)
