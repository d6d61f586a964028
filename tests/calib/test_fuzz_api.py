"""Property: every argument of every :mod:`calib.api` function, given a value of any type, gives a
result or one of the project's named errors (``CalibError``, ``SetupError``, ``RunError``, all
naming the argument) -- never a ``TypeError``, ``AttributeError`` or a bare ``ValueError`` from
``float()`` or numpy. The draws mix wrong types with valid values (numpy integers among them), so
some calls run: on the ``linear`` engine, with ``max_evals = 1``, that takes well under a second.
"""

import math
import os
import tempfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from calib import api
from homog.errors import HomogError
from calib.errors import CalibError
from calib.settings import Settings
from simulators.errors import RunError, SetupError
from simulators.io import write_npz

NAMED = (CalibError, SetupError, RunError, HomogError)  # HomogError: e.g. an unknown convention

#: One value of every kind a caller might pass by mistake (or on purpose: np.int64 is an integer).
VALUES = [None, "abc", "", "1e8", b"x", [1], [], {}, {"a": 1}, (1, 2), np.array([1.0, 2.0]), np.array("x"),
          np.array(3.0), True, False, 1j, -1, 0, 1, 2, math.nan, math.inf, 1e308, np.int64(600), np.float32(0.5),
          np.bool_(True), object(), print]

FUZZ = settings(max_examples=60, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def pfile(packing2d):
    d = tempfile.mkdtemp(prefix="stiffcal-fuzz-api-")
    return write_npz(packing2d, os.path.join(d, "p.npz"))


def _call(fn, *args, **kwargs):
    """``fn(*args, **kwargs)`` from a fresh temporary folder (a valid relative ``out`` such as
    ``"1e8"`` is then made there, not in the folder the tests run from)."""
    import contextlib

    try:
        with contextlib.chdir(tempfile.mkdtemp(prefix="stiffcal-fuzz-api-cwd-")):
            fn(*args, **kwargs)
    except NAMED as exc:
        assert "\n" not in str(exc), str(exc)
        return exc
    except Exception as exc:  # anything else is the bug this property looks for
        raise AssertionError(f"{fn.__name__}(*{args!r:.200}, **{kwargs!r:.200}) raised {type(exc).__name__}: {exc}")
    return None


EVALUATE_ARGS = ["packing", "kn", "ks", "simulator", "case", "progress", "friction", "strain", "damping", "stress",
                 "options", "dim", "convention", "box"]


@FUZZ
@given(st.sampled_from(EVALUATE_ARGS), st.sampled_from(VALUES))
def test_evaluate_arguments_of_any_type(packing2d, name, value):
    args = {"packing": packing2d, "kn": 1e8, "ks": 5e7, "simulator": "linear"}
    kwargs = {}
    (args if name in args else kwargs)[name] = value
    _call(api.evaluate, args["packing"], args["kn"], args["ks"], args["simulator"], **kwargs)


@FUZZ
@given(st.sampled_from(sorted(Settings.__dataclass_fields__) + ["case"]), st.sampled_from(VALUES))
def test_every_setting_of_any_type(name, value):
    _call(api.settings, **{name: value})


@FUZZ
@given(st.sampled_from(["out", "probe", "progress", "on_evaluation", "case", "E", "nu", "tol", "max_evals",
                        "packing", "seed", "method", "surrogate", "mode"]), st.sampled_from(VALUES))
def test_calibrate_arguments_of_any_type(pfile, name, value):
    folder = tempfile.mkdtemp(prefix="stiffcal-fuzz-api-")
    kwargs = {"simulator": "linear", "packing": pfile, "E": 3e6, "nu": 0.2, "max_evals": 1,
              "out": os.path.join(folder, "run"), name: value}
    _call(api.calibrate, **kwargs)


@FUZZ
@given(st.sampled_from(["seeds", "out", "workers", "case", "probe", "progress"]), st.sampled_from(VALUES))
def test_calibrate_ensemble_arguments_of_any_type(name, value):
    folder = tempfile.mkdtemp(prefix="stiffcal-fuzz-api-")
    # a call whose arguments pass runs a real ensemble: two seeds of 60 discs (compacted by numba,
    # since the linear engine does not compact), one linear evaluation each, about a second
    kwargs = {"seeds": "1-2", "out": os.path.join(folder, "ens"), "simulator": "linear", "n": 60, "stress": 1e5,
              "E": 3e6, "nu": 0.2, "max_evals": 1, name: value}
    _call(api.calibrate_ensemble, kwargs.pop("seeds"), kwargs.pop("out"), **kwargs)


@FUZZ
@given(st.sampled_from(["run_dir", "engine", "ratios", "workers", "progress"]), st.sampled_from(VALUES))
def test_scan_arguments_of_any_type(name, value):
    kwargs = {"run_dir": os.path.join(tempfile.mkdtemp(prefix="stiffcal-fuzz-api-"), "none"), name: value}
    _call(api.scan, kwargs.pop("run_dir"), **kwargs)


@FUZZ
@given(st.sampled_from(["packing", "E", "nu", "simulator", "on_failure"]), st.sampled_from(VALUES))
def test_grainlearning_callback_arguments_of_any_type(packing2d, name, value):
    kwargs = {"packing": packing2d, "E": 1e7, "nu": 0.2, "simulator": "linear", name: value}
    _call(api.grainlearning_callback, kwargs.pop("packing"), **kwargs)
