"""Run directories that no signal corrupts and no changed input sneaks into (issue: runs that
cannot be corrupted).

Every test drives the real ``stiffcal calibrate`` in a subprocess: with the exact ``linear``
engine on a small numba-made packing a whole calibration takes about a second, and with the
numba engine itself for the signal tests.
"""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from calib.rundir import RunDirectory
from simulators.atomic import atomic_open
from simulators.io import write_npz

ROOT = Path(__file__).resolve().parents[2]
LINEAR = ("--simulator", "linear", "--E", "2e7", "--nu", "0.15", "--convention", "intrinsic")


def _stiffcal(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "calib.cli.main", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=600)


def _rows(run: Path) -> list[dict]:
    with open(run / "history.csv") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture()
def specimen(tmp_path, packing2d):
    f = tmp_path / "w1" / "p.npz"
    f.parent.mkdir()
    write_npz(packing2d, f)
    return f


def test_resume_from_another_folder_uses_the_same_packing(specimen, tmp_path):
    run = tmp_path / "r"
    first = _stiffcal("calibrate", *LINEAR, "--packing", "p.npz", "-o", str(run), "--json", "--quiet",
                      cwd=specimen.parent)
    assert first.returncode == 0, first.stderr
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["settings"]["packing"] == str(specimen)  # stored absolute
    other = tmp_path / "w2"
    other.mkdir()
    again = _stiffcal("calibrate", "--resume", str(run), "--json", "--quiet", cwd=other)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["x"] == json.loads(first.stdout)["x"]


def test_resume_refuses_a_changed_packing(specimen, tmp_path, packing3d):
    run = tmp_path / "r"
    assert _stiffcal("calibrate", *LINEAR, "--packing", str(specimen), "-o", str(run), "--quiet").returncode == 0
    n_rows = len(_rows(run))
    write_npz(packing3d, specimen)  # another packing under the same name
    out = _stiffcal("calibrate", "--resume", str(run), "--quiet")
    assert out.returncode == 2 and "changed since the run started" in out.stderr, out.stderr
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr
    assert len(_rows(run)) == n_rows


def test_resume_refuses_an_edited_target(specimen, tmp_path):
    run = tmp_path / "r"
    assert _stiffcal("calibrate", *LINEAR, "--packing", str(specimen), "-o", str(run), "--quiet").returncode == 0
    cfg = json.loads((run / "config.json").read_text())
    cfg["settings"]["E"] = 3e7
    (run / "config.json").write_text(json.dumps(cfg))
    out = _stiffcal("calibrate", "--resume", str(run), "--quiet")
    assert out.returncode == 2 and "were edited after the run started" in out.stderr, out.stderr


@pytest.mark.parametrize("edit, words", [
    (lambda s: s.update(bogus=1), "unknown settings: bogus"),
    (lambda s: s.pop("E"), "missing settings: E"),
])
def test_resume_refuses_a_config_with_unknown_or_missing_keys(specimen, tmp_path, edit, words):
    run = tmp_path / "r"
    assert _stiffcal("calibrate", *LINEAR, "--packing", str(specimen), "-o", str(run), "--quiet").returncode == 0
    cfg = json.loads((run / "config.json").read_text())
    edit(cfg["settings"])
    (run / "config.json").write_text(json.dumps(cfg))
    out = _stiffcal("calibrate", "--resume", str(run), "--quiet")
    assert out.returncode == 2 and words in out.stderr and "Traceback" not in out.stderr, out.stderr


@pytest.mark.parametrize("extra", [("--E", "3e7"), ("-o", "elsewhere"), ("--option", "solver=cg")])
def test_options_given_with_resume_are_refused_not_ignored(specimen, tmp_path, extra):
    run = tmp_path / "r"
    assert _stiffcal("calibrate", *LINEAR, "--packing", str(specimen), "-o", str(run), "--quiet").returncode == 0
    out = _stiffcal("calibrate", "--resume", str(run), *extra, "--quiet")
    assert out.returncode == 2 and "would be ignored" in out.stderr, out.stderr


def test_torn_last_row_is_dropped_said_and_rerun(specimen, tmp_path):
    run = tmp_path / "r"
    full = _stiffcal("calibrate", *LINEAR, "--packing", str(specimen), "-o", str(run), "--json", "--quiet")
    assert full.returncode == 0, full.stderr
    text = (run / "history.csv").read_text()
    assert text.count("\n") >= 3
    torn = text[: len(text) - 25]  # cut the last row mid-way, as a kill during the write would
    (run / "history.csv").write_text(torn)
    (run / "result.json").unlink()
    again = _stiffcal("calibrate", "--resume", str(run), "--json", "--quiet")
    assert again.returncode == 0, again.stderr
    assert "cut off mid-write" in again.stderr
    assert json.loads(again.stdout)["x"] == json.loads(full.stdout)["x"]
    def no_time(t):  # the wall time, and the row digest that covers it
        return [line.split(",")[:9] + line.split(",")[10:-1] for line in t.splitlines()]

    # the cut evaluation was run again; every row but its wall time is as before
    assert no_time((run / "history.csv").read_text()) == no_time(text)


@pytest.mark.parametrize("args", [
    ("--E", "-1e7", "--nu", "0.2"),              # a negative number in scientific notation
    ("--E", "1e7", "--nu", "0.2", "--n", "1"),   # one particle
    ("--E", "1e7", "--nu", "0.2", "--seed", "-3"),
    ("--simulator", "linear", "--packing", "missing.npz", "--E", "1e7", "--nu", "0.2"),
])
def test_refused_input_creates_nothing_so_the_fix_can_reuse_the_name(args, tmp_path):
    run = tmp_path / "r"
    out = _stiffcal("calibrate", *args, "-o", str(run), "--quiet")
    assert out.returncode == 2, out.stderr
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr, out.stderr
    assert not run.exists()


def test_output_path_that_is_a_file_is_refused(tmp_path):
    f = tmp_path / "taken"
    f.write_text("x")
    out = _stiffcal("calibrate", "--E", "1e7", "--nu", "0.2", "-o", str(f), "--quiet")
    assert out.returncode == 2 and "is an existing file" in out.stderr, out.stderr
    assert f.read_text() == "x"


#: ``stiffcal`` with a SIGTERM sent to itself right after the first history row of engine ENGINE
#: is written: the signal arrives at that moment on any machine (a signal sent from outside once a
#: row appears raced the run's end, half a second later here, and the figures after it)
SIGTERM_AFTER_ROW = r"""
import os, signal, sys
from calib.rundir import RunDirectory
engine, append = sys.argv.pop(1), RunDirectory.append
def append_then_terminate(self, ev):
    append(self, ev)
    if ev.engine == engine and not getattr(RunDirectory, "signalled", False):
        RunDirectory.signalled = True
        os.kill(os.getpid(), signal.SIGTERM)
RunDirectory.append = append_then_terminate
from calib.cli.main import main
sys.exit(main(sys.argv[1:]))
"""
SIGTERM_CASE = ("--n", "200", "--E", "1e7", "--nu", "0.2", "--seed", "2")


@pytest.fixture(scope="module")
def sigterm_reference(tmp_path_factory):
    ref = _stiffcal("calibrate", *SIGTERM_CASE, "-o", str(tmp_path_factory.mktemp("sig") / "ref"), "--json",
                    "--quiet")
    assert ref.returncode == 0, ref.stderr
    return json.loads(ref.stdout)


@pytest.mark.parametrize("engine", ["linear", "numba"])  # in the surrogate's search; after the judge's row
def test_sigterm_is_an_interrupt_not_a_result_and_resumes_to_the_same_answer(tmp_path, sigterm_reference, engine):
    run = tmp_path / "r"
    proc = subprocess.run([sys.executable, "-c", SIGTERM_AFTER_ROW, engine, "calibrate", *SIGTERM_CASE, "-o",
                           str(run), "--quiet"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    err = proc.stderr
    assert proc.returncode == 130, err
    assert f"--resume {run}" in err and "Traceback" not in err
    assert [r["engine"] for r in _rows(run)][-1] == engine  # stopped right after that row
    assert not (run / "result.json").exists() and not (run / "convergence.png").exists()
    again = _stiffcal("calibrate", "--resume", str(run), "--json", "--quiet")
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["x"] == sigterm_reference["x"]


def test_sigkill_at_any_moment_leaves_a_resumable_run(tmp_path):
    """Kill -9 the run at several moments (compaction, packing write, evaluations); each time the
    directory resumes, and the last answer equals an uninterrupted run's."""
    case = ("--n", "200", "--E", "1e7", "--nu", "0.2", "--seed", "3")
    ref = _stiffcal("calibrate", *case, "-o", str(tmp_path / "ref"), "--json", "--quiet")
    assert ref.returncode == 0, ref.stderr
    run = tmp_path / "r"
    first = [sys.executable, "-m", "calib.cli.main", "calibrate", *case, "-o", str(run), "--quiet"]
    resume = [sys.executable, "-m", "calib.cli.main", "calibrate", "--resume", str(run), "--quiet"]
    for k, delay in enumerate((0.3, 1.0, 1.8, 2.6, 3.4)):
        cmd = resume if RunDirectory(run).config_file.exists() else first
        proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
        leftovers = [p.name for p in run.glob(".*.tmp")] if run.exists() else []
        assert len(leftovers) <= 1  # at most the one temporary that a kill cut short
        for p in run.glob(".*.tmp") if run.exists() else []:
            p.unlink()
    final = _stiffcal(*(resume[3:] if RunDirectory(run).config_file.exists() else first[3:]), "--json")
    assert final.returncode == 0, final.stderr
    assert json.loads(final.stdout)["x"] == json.loads(ref.stdout)["x"]


def test_atomic_open_leaves_the_old_file_when_the_write_fails(tmp_path):
    f = tmp_path / "a.txt"
    f.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_open(f) as fh:
            fh.write("new, half")
            raise RuntimeError("cut")
    assert f.read_text() == "old" and os.listdir(tmp_path) == ["a.txt"]
