"""A run directory is one run, written by one process (issue 27, items 1 and 2).

Each test drives the real ``stiffcal calibrate`` in a subprocess (the exact ``linear`` engine on
a small numba-made packing, about a second a run). Where a second writer is needed, the test
process itself holds the lock, so nothing depends on how fast either process runs.
"""

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from calib.errors import RunDirectoryError
from calib.rundir import RunDirectory
from calib.runlock import RunLock
from simulators.io import write_npz

ROOT = Path(__file__).resolve().parents[2]
LINEAR = ("--simulator", "linear", "--E", "2e7", "--nu", "0.15", "--convention", "intrinsic")


def _stiffcal(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "calib.cli.main", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=600)


def _rows(run: Path) -> list[dict]:
    with open(run / "history.csv") as fh:
        return list(csv.DictReader(fh))


def _one_line(out) -> str:
    assert out.returncode == 2, (out.returncode, out.stderr)
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr, out.stderr
    return out.stderr


@pytest.fixture()
def specimen(tmp_path, packing2d):
    f = tmp_path / "p.npz"
    write_npz(packing2d, f)
    return f


@pytest.fixture()
def finished(specimen, tmp_path):
    run = tmp_path / "r"
    out = _stiffcal("calibrate", *LINEAR, "--packing", str(specimen), "-o", str(run), "--quiet")
    assert out.returncode == 0, out.stderr
    return run


# ------------------------------------------------------------------------------ item 1: one writer
def test_resume_while_another_process_writes_is_refused_naming_it(finished):
    rows = _rows(finished)
    lock = RunLock(finished)
    lock.acquire()  # this test process plays the run that is still writing
    try:
        err = _one_line(_stiffcal("calibrate", "--resume", str(finished), "--quiet"))
    finally:
        lock.release()
    assert str(finished) in err and "in use by process" in err and f"process {__import__('os').getpid()}" in err
    assert _rows(finished) == rows
    again = _stiffcal("calibrate", "--resume", str(finished), "--quiet")  # free again: the resume goes on
    assert again.returncode == 0, again.stderr
    assert len(_rows(finished)) == len(rows)  # replayed from the history, nothing written twice


def test_a_new_run_on_a_directory_being_written_is_refused(specimen, tmp_path):
    run = tmp_path / "new"
    run.mkdir()
    lock = RunLock(run)
    lock.acquire()
    try:
        err = _one_line(_stiffcal("calibrate", *LINEAR, "--packing", str(specimen), "-o", str(run), "--quiet"))
    finally:
        lock.release()
    assert "in use by process" in err
    assert not (run / "config.json").exists() and not (run / "history.csv").exists()


def test_a_killed_writer_leaves_no_stale_lock(finished):
    """kill -9 of the lock holder: the kernel frees the lock, the next resume runs."""
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys, time; from calib.runlock import RunLock; RunLock(sys.argv[1]).acquire(); "
        "print('locked', flush=True); time.sleep(600)"), str(finished)], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        assert "in use by process" in _one_line(_stiffcal("calibrate", "--resume", str(finished), "--quiet"))
    finally:
        holder.kill()
        holder.wait(timeout=60)
    out = _stiffcal("calibrate", "--resume", str(finished), "--quiet")
    assert out.returncode == 0, out.stderr


def test_a_seed_is_not_resumed_while_its_ensemble_runs(finished, tmp_path):
    ens = tmp_path / "ens"
    ens.mkdir()
    (ens / "ensemble_config.json").write_text("{}")  # what makes ens an ensemble directory
    seed = ens / "seed-1"
    shutil.copytree(finished, seed)
    lock = RunLock(ens, "ensemble")
    lock.acquire()
    try:
        err = _one_line(_stiffcal("calibrate", "--resume", str(seed), "--quiet"))
    finally:
        lock.release()
    assert "is a seed of the ensemble" in err and "in use by process" in err


def test_lock_is_exclusive_within_one_process_and_reusable_after_release(tmp_path):
    a, b = RunLock(tmp_path), RunLock(tmp_path)
    a.acquire()
    a.acquire()  # idempotent for its holder
    with pytest.raises(RunDirectoryError, match="in use by process"):
        b.acquire()
    a.release()
    b.acquire()
    b.release()


# ------------------------------------------------------------------------ item 2: one run, one set of files
def test_a_config_copied_from_another_run_is_refused(specimen, tmp_path, finished):
    other = tmp_path / "other"
    out = _stiffcal("calibrate", "--simulator", "linear", "--E", "3e7", "--nu", "0.1", "--convention", "intrinsic",
                    "--packing", str(specimen), "-o", str(other), "--quiet")
    assert out.returncode == 0, out.stderr
    rows = _rows(finished)
    (finished / "result.json").unlink()
    shutil.copy(other / "config.json", finished / "config.json")
    err = _one_line(_stiffcal("calibrate", "--resume", str(finished), "--quiet"))
    assert "history.csv" in err and "line 2" in err and "two runs" in err
    assert _rows(finished) == rows and not (finished / "result.json").exists()


def test_an_edited_history_value_is_refused_naming_the_line(finished):
    lines = (finished / "history.csv").read_text().splitlines(keepends=True)
    cells = lines[2].split(",")
    cells[3] = repr(float(cells[3]) * 1.01)  # E* of the second evaluation, 1% off
    lines[2] = ",".join(cells)
    (finished / "history.csv").write_text("".join(lines))
    err = _one_line(_stiffcal("calibrate", "--resume", str(finished), "--quiet"))
    assert "line 3" in err and "does not belong" in err


def test_a_packing_the_config_does_not_know_is_refused(finished, specimen):
    shutil.copy(specimen, finished / "packing.npz")
    err = _one_line(_stiffcal("calibrate", "--resume", str(finished), "--quiet"))
    assert "packing.npz" in err and "two runs" in err


def test_history_rows_chain_to_the_run_id(finished):
    """The digest column is the documented SHA-256 chain, recomputed here independently."""
    import hashlib

    run_id = json.loads((finished / "config.json").read_text())["run_id"]
    prev = run_id
    lines = (finished / "history.csv").read_text().splitlines()
    assert lines[0].endswith(",digest")
    for line in lines[1:]:
        body, digest = line.rsplit(",", 1)
        assert digest == hashlib.sha256(f"{prev}\n{body}".encode()).hexdigest()[:16]
        prev = digest


def test_discarding_a_refused_run_removes_the_folders_it_made(tmp_path):
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "mine.txt").write_text("x")
    rd = RunDirectory(tmp_path / "runs" / "deep" / "r")
    rd.lock()
    rd.create({"E": 1.0})
    rd.discard_new()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep"]
    rd2 = RunDirectory(keep)  # a folder the user made and keeps files in stays
    rd2.lock()
    rd2.create({"E": 1.0})
    rd2.discard_new()
    assert sorted(p.name for p in keep.iterdir()) == ["mine.txt"]


# ------------------------------------------------------------ item 3: outputs never overwrite inputs
def _digests(folder: Path) -> dict:
    import hashlib

    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.mark.parametrize("argv, words", [
    (("export", "{run}", "--to", "json", "-o", "{run}/result.json"), "is a file of the run directory"),
    (("export", "{run}", "--to", "lammps", "-o", "{run}/history.csv"), "is a file of the run directory"),
    (("export", "{run}", "--to", "lammps", "-o", "{run}/contact_model.lmp"), "is a file of the run directory"),
    (("pack", "--n", "50", "-o", "{tmp}/out.npz", "--export-text", "{tmp}/out.npz"), "name the same file"),
    (("pack", "--from", "{packing}", "-o", "{packing}"), "is the input --from"),
    (("pack", "--from", "{link}", "-o", "{packing}"), "is the input --from"),
    (("pack", "--from", "{packing}", "-o", "{tmp}/x.npz", "--export-vtk", "{tmp}/v", "--export-text",
      "{tmp}/v_contacts.vtk"), "name the same file"),
    (("test", "--packing", "{packing}", "--kn", "1e8", "--ks", "5e7", "--out-dir", "{run}"), "is a calibration run"),
    (("test", "--packing", "{packing}", "--kn", "1e8", "--ks", "5e7", "--out-dir", "{packing}"), "is an existing file"),
    (("export", "{run}", "--to", "json", "-o", "{tmp}"), "is an existing folder"),
])
def test_an_output_that_would_replace_an_input_or_a_run_file_is_refused(finished, specimen, tmp_path, argv, words):
    link = tmp_path / "link.npz"
    link.symlink_to(specimen)
    fill = {"run": str(finished), "packing": str(specimen), "link": str(link), "tmp": str(tmp_path)}
    before, files_before = _digests(finished), _digests(tmp_path)
    err = _one_line(_stiffcal(*(a.format(**fill) for a in argv)))
    assert words in err
    assert _digests(finished) == before and _digests(tmp_path) == files_before  # nothing written, nothing replaced


def test_export_beside_a_run_is_fine(finished, tmp_path):
    out = _stiffcal("export", str(finished), "--to", "lammps", "-o", str(finished / "mine.lmp"))
    assert out.returncode == 0, out.stderr
    assert "pair_style" in (finished / "mine.lmp").read_text()


# ------------------------------------------------------------------ item 4: missing metadata is an error
def test_export_of_a_run_without_its_config_is_refused_not_guessed(finished):
    (finished / "config.json").unlink()
    err = _one_line(_stiffcal("export", str(finished), "--to", "lammps"))
    assert "no config.json" in err


@pytest.mark.parametrize("content", ["[1]", "[]", '{"version": 3, "settings": {"dim": "abc"}}', "\u0000\u00ff"])
def test_export_of_a_run_whose_config_has_the_wrong_type_is_refused(finished, content):
    (finished / "config.json").write_text(content)
    _one_line(_stiffcal("export", str(finished), "--to", "lammps"))


# ------------------------------------------------------- item 5: filesystem faults, one line, resumable
def _limited(limit_bytes: int):
    """A child whose files may not grow past ``limit_bytes`` (the kernel answers EFBIG, a real fault)."""
    def preexec():
        import resource
        import signal

        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    return preexec


def test_a_write_fault_mid_run_is_one_line_and_the_run_resumes_to_the_same_answer(specimen, tmp_path, finished):
    run = tmp_path / "limited"
    cmd = [sys.executable, "-m", "calib.cli.main", "calibrate", *LINEAR, "--packing", str(specimen), "-o", str(run),
           "--quiet"]
    # config and history fit in 20 kB, the figures do not
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600, preexec_fn=_limited(20_000))
    err = _one_line(out)
    assert "cannot write" in err and "file too large" in err and f"--resume {run}" in err
    again = _stiffcal("calibrate", "--resume", str(run), "--json", "--quiet")
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["x"] == json.loads((finished / "result.json").read_text())["x"]
    keys = ("kn", "ks", "E", "nu", "error")
    assert [[r[k] for k in keys] for r in _rows(run)] == [[r[k] for k in keys] for r in _rows(finished)]


def test_a_write_fault_at_the_start_leaves_nothing(specimen, tmp_path):
    run = tmp_path / "limited" / "r"
    cmd = [sys.executable, "-m", "calib.cli.main", "calibrate", *LINEAR, "--packing", str(specimen), "-o", str(run),
           "--quiet"]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600, preexec_fn=_limited(0))
    assert "cannot write" in _one_line(out)
    assert not (tmp_path / "limited").exists()


@pytest.fixture()
def readonly(tmp_path):
    """A read-only folder: chmod for a user, a read-only tmpfs for root (whom chmod does not stop)."""
    import os

    d = tmp_path / "ro"
    d.mkdir()
    if os.geteuid() != 0:
        d.chmod(0o555)
        yield d
        d.chmod(0o755)
        return
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(d)], capture_output=True).returncode:
        pytest.skip("cannot mount a read-only tmpfs here")
    try:
        yield d
    finally:
        subprocess.run(["umount", str(d)], capture_output=True)


@pytest.mark.parametrize("argv", [
    ("pack", "--n", "30", "-o", "{ro}/p.npz"),
    ("test", "--packing", "{packing}", "--kn", "1e8", "--ks", "5e7", "--out-dir", "{ro}/t"),
    ("export", "{run}", "--to", "yade", "-o", "{ro}/m.py"),
    ("calibrate", *LINEAR, "--packing", "{packing}", "-o", "{ro}/r"),
])
def test_a_read_only_folder_is_refused_in_one_line_before_any_work(readonly, finished, specimen, argv):
    fill = {"ro": str(readonly), "packing": str(specimen), "run": str(finished)}
    err = _one_line(_stiffcal(*(a.format(**fill) for a in argv), "--quiet" if argv[0] != "export" else "--json"))
    assert "read-only" in err or "permission denied" in err


# ------------------------------------------------------------- item 6: every input checked before work
@pytest.mark.parametrize("argv, words", [
    (("calibrate", "--workers=-1", "--seeds", "1-2", "-o", "{tmp}/e"), "workers = -1 must be an integer from 1"),
    (("calibrate", "--workers", "0", "--seeds", "1-2", "-o", "{tmp}/e"), "workers = 0"),
    (("calibrate", "--seeds", "1-100000", "-o", "{tmp}/e"), "more than 1000 seeds"),
    (("calibrate", "--E", "1e7", "--nu", "0.2", "--scan-points", "5", "-o", "{tmp}/e"), "--scan-points"),
    (("calibrate", "--E", "1e7", "--nu", "0.2", "--scan", "--scan-simulator", "nosuch", "-o", "{tmp}/e"),
     "--scan-simulator"),
    (("calibrate", "--E", "1e7", "--nu", "0.2", "--scan", "--scan-points", "1", "-o", "{tmp}/e"),
     "--scan-points = 1"),
    (("calibrate", "--E", "1e7", "--nu", "0.2", "--box", "0,1,0,1", "-o", "{tmp}/e"), "--box"),
    (("calibrate", "--E", "1e7", "--nu", "0.2", "--eta-n=-1", "-o", "{tmp}/e"), "eta_n = -1.0 is outside"),
    (("calibrate", "--packing", "{text}", "--E", "1e6", "--nu", "0.2", "-o", "{tmp}/e"), "needs --stress"),
    (("calibrate", "--packing", "{text}", "--stress", "1e5", "--box", "0,nan,0,1", "--E", "1e6", "--nu", "0.2",
      "-o", "{tmp}/e"), "--box = '0,nan,0,1'"),
    (("pack", "--n", "50", "--max-steps", "0", "-o", "{tmp}/q.npz"), "max_steps = 0"),
    (("export", "--kn", "1e7", "--ks", "5e6", "--nu", "5", "--to", "lammps"), "nu = 5.0 is outside"),
    (("test", "--packing", "{packing}", "--kn", "1e7", "--ks", "5e6", "--out-dir", "{packing}"), "existing file"),
    (("calibrate", "--simulator", "linear", "--packing", "{packing}", "--E", "2e7", "--nu", "0.15", "--option", "a=1",
      "-o", "{tmp}/e"), "unknown option(s) a for simulator 'linear'"),
    (("calibrate", "--packing", "{packing}", "--E", "2e7", "--nu", "0.15", "--option", "a=1", "-o", "{tmp}/e"),
     "numba engine option 'a' is unknown"),
])
def test_bad_input_is_one_line_before_any_work_and_leaves_nothing(specimen, tmp_path, argv, words):
    from simulators.io import write_text_packing, load_packing

    text = tmp_path / "p.txt"
    write_text_packing(load_packing(specimen), text)
    before = sorted(p.name for p in tmp_path.iterdir())
    fill = {"tmp": str(tmp_path), "packing": str(specimen), "text": str(text)}
    assert words in _one_line(_stiffcal(*(a.format(**fill) for a in argv)))
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_a_calibration_on_an_engine_that_cannot_pack_compacts_with_numba(tmp_path):
    """The linear engine tests but does not compact: the run's specimen is compacted by numba and kept."""
    run = tmp_path / "r"
    out = _stiffcal("calibrate", "--simulator", "linear", "--n", "120", "--E", "1e7", "--nu", "0.2", "-o", str(run),
                    "--json", "--quiet")
    assert out.returncode in (0, 3), out.stderr
    from simulators.io import load_packing

    assert load_packing(run / "packing.npz").meta.get("engine") == "numba"
    assert {r["engine"] for r in _rows(run)} == {"linear"}


# ---------------------------------------------------------------- item 10: one line on stderr, the right name
def test_a_target_warning_is_not_printed_before_a_refusal(tmp_path):
    """paper-1's target (E = 10 x the confining stress) warns when the run starts; refused before, only the error."""
    from calib.diagnostics import target_warnings
    from calib.problem import make_target
    from calib.settings import from_preset

    s = from_preset("paper-1")
    assert target_warnings(make_target(s), s.stress)  # the case warns once it runs ...
    run = tmp_path / "r"
    run.mkdir()
    lock = RunLock(run)
    lock.acquire()
    try:  # ... but this run is refused first: the one line is the refusal
        err = _one_line(_stiffcal("calibrate", "--case", "paper-1", "-o", str(run), "--quiet"))
    finally:
        lock.release()
    assert "in use by process" in err and "confining stress" not in err


def test_an_output_that_is_a_device_or_fifo_is_refused_and_left_as_it_is(finished, tmp_path):
    """The rename of an atomic write would replace a device or FIFO with a file (as root, /dev/zero too)."""
    import os
    import stat

    from simulators.atomic import check_replaceable
    from simulators.errors import OutputError

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    err = _one_line(_stiffcal("export", str(finished), "--to", "lammps", "-o", str(fifo)))
    assert "it is a FIFO, not a file" in err and stat.S_ISFIFO(os.stat(fifo).st_mode)
    err = _one_line(_stiffcal("pack", "--n", "30", "-o", str(tmp_path / "new.npz"), "--export-text", str(fifo)))
    assert "FIFO" in err and not (tmp_path / "new.npz").exists()
    with pytest.raises(OutputError, match="it is a device, not a file"):
        check_replaceable("/dev/null")  # looked at, never written


def test_an_interrupt_while_the_commands_load_is_exit_130_not_a_traceback(monkeypatch, capsys):
    """SIGTERM (turned into KeyboardInterrupt) can land while the subcommand modules import."""
    import calib.cli.main as cli

    def interrupted():
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "build_parser", interrupted)
    assert cli.main(["calibrate"]) == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "interrupted" in err and "Traceback" not in err


def test_numpy_runtime_warnings_stay_off_stderr_unless_verbose(specimen):
    """Kn = 1e308 overflows the linear engine's blocks (numpy warns) before the run fails in one line."""
    argv = ("test", "--packing", str(specimen), "--kn", "1e308", "--ks", "1e308", "--simulator", "linear")
    out = _stiffcal(*argv)
    assert out.returncode == 1 and out.stderr.count("\n") == 1 and "overflow float64" in out.stderr, out.stderr
    assert "RuntimeWarning" in _stiffcal("-v", *argv).stderr  # the warnings are there, for who asks
