"""A LAMMPS run that fails becomes a named error with the LAMMPS message, never a hang."""

import pytest

pytest.importorskip("lammps")

from simulators.errors import BlowUpError, ConvergenceError, RunError, SetupError  # noqa: E402
from simulators.io import write_npz  # noqa: E402
from simulators.lammps.errors import (  # noqa: E402
    LammpsBlowUpError,
    LammpsLaunchError,
    LammpsTimeoutError,
)
from simulators.lammps.simulator import LammpsDEM  # noqa: E402
from simulators.spec import TestParams  # noqa: E402


def test_absurd_timestep_is_a_blow_up_with_the_lammps_message(packing2d):
    with pytest.raises(LammpsBlowUpError) as info:
        LammpsDEM().run_test(packing2d, "fixed_lateral", TestParams(options={"dt_safety": 8.0}))
    e = info.value
    assert isinstance(e, BlowUpError) and isinstance(e, RunError)
    assert "Lost atoms" in e.lammps_message and "Lost atoms" in str(e)
    assert e.returncode == 3 and "dt_safety" in str(e) and "\n" not in str(e)


def test_particles_on_top_of_each_other_are_reported(packing2d):
    x = packing2d.positions.copy()
    x[1] = x[0]  # zero distance: LAMMPS's contact normal would be NaN; refused before LAMMPS starts
    with pytest.raises(SetupError, match="particles 0 and 1 have the same centre"):
        LammpsDEM().run_test(packing2d.replace(positions=x), "fixed_lateral", TestParams())


def test_equilibrium_out_of_budget_is_a_convergence_error(packing2d):
    params = TestParams(options={"eq_max_steps": 200, "eq_min_steps": 400})
    with pytest.raises(ConvergenceError, match="not in equilibrium after 200 steps"):
        LammpsDEM().run_test(packing2d, "fixed_lateral", params)


def test_mpi_launch_failures_say_why(packing2d):
    with pytest.raises(LammpsLaunchError, match="does not exist"):
        LammpsDEM().run_test(packing2d, "fixed_lateral",
                             TestParams(options={"ranks": 2, "mpirun": "/nonexistent/mpirun"}))
    with pytest.raises(LammpsLaunchError, match="MPI launch failed") as info:
        LammpsDEM().run_test(packing2d, "fixed_lateral", TestParams(options={"ranks": 2, "mpi_args": "--no-such-flag"}))
    assert info.value.returncode not in (0, None)


def test_a_worker_past_its_timeout_is_stopped(packing2d):
    # a loading 4000 times the default length: no machine finishes it inside the timeout
    with pytest.raises(LammpsTimeoutError, match="timeout = 0.5 s"):
        LammpsDEM().run_test(packing2d, "fixed_lateral", TestParams(options={"timeout": 0.5, "load_time": 4000.0}))


@pytest.mark.parametrize("opts, words", [
    ({"threads": 2}, "valid options: ranks"),
    ({"ranks": 0}, "ranks = 0"),
    ({"ranks": 1.5}, "must be an integer"),
    ({"keep": "maybe"}, "true or false"),
])
def test_bad_options_are_refused_before_any_run(packing2d, opts, words):
    with pytest.raises(SetupError, match=words):
        LammpsDEM().run_test(packing2d, "fixed_lateral", TestParams(options=opts))


def test_a_worker_whose_stiffcal_process_dies_stops(tmp_path, packing2d):
    """Killing the stiffcal process (SIGKILL: no clean-up) does not leave LAMMPS running."""
    import glob
    import json
    import subprocess
    import sys
    import time

    f = tmp_path / "p.npz"
    write_npz(packing2d, f)
    code = ("import sys; from simulators.io import load_packing; from simulators.lammps.simulator import LammpsDEM; "
            "from simulators.spec import TestParams; "
            f"LammpsDEM().run_test(load_packing({str(f)!r}), 'fixed_lateral', "
            f"TestParams(options={{'load_time': 4000.0, 'workdir': {str(tmp_path)!r}}}))")
    parent = subprocess.Popen([sys.executable, "-c", code])
    try:
        t0 = time.monotonic()
        while not glob.glob(str(tmp_path / "stiffcal-lammps-*" / "progress")) and time.monotonic() - t0 < 60:
            time.sleep(0.1)
    finally:
        parent.kill()
        parent.wait()
    t0 = time.monotonic()
    while not glob.glob(str(tmp_path / "stiffcal-lammps-*" / "error_r*.json")) and time.monotonic() - t0 < 60:
        time.sleep(0.1)
    (err,) = glob.glob(str(tmp_path / "stiffcal-lammps-*" / "error_r*.json"))
    with open(err) as fh:
        assert json.load(fh)["type"] == "Orphaned"
