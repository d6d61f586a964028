"""`stiffcal plugins` and a real third-party plugin installed with pip (examples/stiffcal-affine).

The plugin is installed into a private target folder (no change to the running environment) and
discovered through its entry point in a subprocess; its simulator is then run through the CLI
on a saved packing and must reproduce the generalised kinematic solution (Eq. 13) of the
packing's own contacts.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from simulators.io import write_npz

ROOT = Path(__file__).resolve().parents[2]
PLUGIN = ROOT / "examples" / "stiffcal-affine"


def _stiffcal(*args, env=None):
    return subprocess.run([sys.executable, "-m", "calib.cli.main", *args], capture_output=True, text=True,
                          env=env, cwd=ROOT, timeout=600)


def test_plugins_lists_builtins_as_json():
    out = _stiffcal("plugins", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    rows = {r["name"]: r for r in data["simulators"]}
    assert rows["numba"]["source"] == "built-in" and rows["numba"]["dims"] == [2, 3]
    import importlib.util

    if importlib.util.find_spec("lammps") is not None:
        assert data["failed"] == []
    else:  # the optional engine is listed as unavailable with its install command, nothing else fails
        assert [f["plugin"] for f in data["failed"]] == ["simulators.lammps.simulator"]


def test_unknown_simulator_is_one_line_exit_2():
    out = _stiffcal("calibrate", "--simulator", "nosuch", "-o", "/tmp/never-written")
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "nosuch" in out.stderr and "numba" in out.stderr
    assert "Traceback" not in out.stderr


@pytest.fixture(scope="module")
def installed_plugin(tmp_path_factory):
    target = tmp_path_factory.mktemp("site")
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                        "--target", str(target), str(PLUGIN)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(target), str(ROOT), env.get("PYTHONPATH", "")])
    return env


def test_installed_plugin_is_discovered_with_its_distribution(installed_plugin):
    out = _stiffcal("plugins", "--json", env=installed_plugin)
    assert out.returncode == 0, out.stderr
    rows = {r["name"]: r for r in json.loads(out.stdout)["simulators"]}
    assert rows["affine"]["source"] == "stiffcal-affine 0.1.0"
    assert rows["affine"]["can_pack"] is False


def test_plugin_runs_through_the_cli(installed_plugin, packing2d, tmp_path):
    from homog.conventions import lame_to_young
    from homog.generalised import stiffness_tensor
    from simulators.contacts import contacts_from_geometry

    f = tmp_path / "p.npz"
    write_npz(packing2d, f)
    out = _stiffcal("test", "--simulator", "affine", "--packing", str(f), "--kn", "1e8", "--ks", "5e7",
                    "--convention", "intrinsic", "--out-dir", str(tmp_path / "t"), "--json", "--quiet",
                    env=installed_plugin)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    c = contacts_from_geometry(packing2d)
    C = stiffness_tensor(c.branch[c.normal_force > 0], 1e8, 5e7, packing2d.volume)
    # fixed lateral walls: slope C_yyyy of Eq. 13 of this very packing
    assert got["slope_fixed"] == pytest.approx(C[1, 1, 1, 1], rel=1e-9)
    assert np.isfinite(got["E"]) and got["convention"] == "intrinsic"
