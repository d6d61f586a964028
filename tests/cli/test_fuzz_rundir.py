"""Property: a finished run directory whose ``config.json`` or ``result.json`` was edited into any
JSON -- the wrong type at the top (``[1]``, ``[]``, ``"x"``), a field deleted, a field of the
wrong type (``settings.dim = "abc"``, ``x.kn = null``) -- gets exit status 0, 2 or 3 from every
command that reads it (``scan``, ``export``, ``calibrate --resume``), never a traceback; a
refusal is one line.

One allowance, as in ``test_fuzz_cli``: an edit that leaves a valid record the physics cannot
meet (``x.kn = 1e308`` for the scan to start from) may end in exit 1 with one ``run failed`` line.

The run directory is made once (the ``linear`` engine calibrates the fuzz packing in seconds) and
copied for each example; commands run in-process through ``calib.cli.main.main``.
"""

import copy
import json
import os
import shutil
import tempfile

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from .test_fuzz_cli import _packing_file, _run

#: JSON values of every type, and values of the right type that break ranges.
WRONG_JSON = [None, True, False, 0, -1, 2.5, 1e308, -1e308, 10**30, "abc", "", "1e8", "nan", [], [1], [None],
              {}, {"a": 1}, {"kn": "x"}]

#: Whole documents of the wrong shape.
WRONG_DOCS = [[1], [], "x", None, 5, {}, {"settings": []}, {"settings": None}, {"x": None}, {"version": "2"}]

DOC_EDITS = st.one_of(
    st.tuples(st.just("whole"), st.sampled_from(WRONG_DOCS)),
    st.tuples(st.sampled_from(["delete", "replace"]), st.lists(st.integers(0, 60), min_size=1, max_size=3),
              st.sampled_from(WRONG_JSON)),
)

FUZZ = settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])

_RUN = {}


def _finished_run() -> str:
    """A finished calibration's run directory (made once)."""
    if "dir" not in _RUN:
        folder = tempfile.mkdtemp(prefix="stiffcal-fuzz-rundir-")
        _packing_file(folder)
        rc, text = _run(["calibrate", "--simulator", "linear", "--packing", "given.npz", "--E", "3e6", "--nu", "0.2",
                         "-o", "run", "--json"], folder)
        assert rc == 0, text
        _RUN["dir"] = folder
    return _RUN["dir"]


def _edit(doc, edit):
    """``doc`` with one edit of :data:`DOC_EDITS` applied: the keys are picked by index at each level."""
    if edit[0] == "whole":
        return copy.deepcopy(edit[1])
    op, picks, value = edit
    doc = copy.deepcopy(doc)
    node, key = None, None
    cur = doc
    for k in picks:
        if isinstance(cur, dict) and cur:
            key = sorted(cur)[k % len(cur)]
        elif isinstance(cur, list) and cur:
            key = k % len(cur)
        else:
            break
        node, cur = cur, cur[key]
    if node is None:
        return copy.deepcopy(value)
    if op == "delete":
        del node[key]
    else:
        node[key] = copy.deepcopy(value)
    return doc


def _copy_run() -> str:
    folder = tempfile.mkdtemp(prefix="stiffcal-fuzz-rundir-")
    src = _finished_run()
    shutil.copytree(os.path.join(src, "run"), os.path.join(folder, "run"))
    shutil.copy(os.path.join(src, "given.npz"), os.path.join(folder, "given.npz"))
    return folder


COMMANDS = {
    "scan": ["scan", "run", "--points", "3", "--range", "0.3,1", "--json"],
    "export": ["export", "run", "--to", "json"],
    "resume": ["calibrate", "--resume", "run", "--json"],
}


@FUZZ
@given(st.sampled_from(["config.json", "result.json"]), DOC_EDITS, st.sampled_from(sorted(COMMANDS)))
def test_edited_run_directory_records_never_trace_back(name, edit, cmd):
    folder = _copy_run()
    path = os.path.join(folder, "run", name)
    with open(path) as fh:
        doc = json.load(fh)
    with open(path, "w") as fh:
        json.dump(_edit(doc, edit), fh)
    rc, text = _run(COMMANDS[cmd], folder, run_may_fail=True)
    if rc == 2:
        assert text.strip().count("\n") == 0, text


@settings(max_examples=10, deadline=None, derandomize=True)
@given(st.sampled_from(["config.json", "result.json"]), st.binary(max_size=200), st.sampled_from(sorted(COMMANDS)))
def test_garbage_run_directory_records_never_trace_back(name, data, cmd):
    folder = _copy_run()
    with open(os.path.join(folder, "run", name), "wb") as fh:
        fh.write(data)
    rc, text = _run(COMMANDS[cmd], folder, run_may_fail=True)
    if rc == 2:
        assert text.strip().count("\n") == 0, text


def test_the_unedited_run_directory_works_with_every_command():
    """The baseline: every command succeeds on the run as written (so the properties test edits)."""
    for cmd, argv in COMMANDS.items():
        rc, text = _run(argv, _copy_run())
        assert rc == 0, (cmd, text)
