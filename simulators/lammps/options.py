"""Engine options of the LAMMPS engine (``spec.options`` / ``params.options``) and their defaults.

The procedure's options mean what they mean for the numba engine and have the same defaults
(both take them from ``simulators/procedure_options.py``), so one set of tolerances gives the
same procedure in both engines.

=====================  =========  ===========================================================
option                 default    meaning
=====================  =========  ===========================================================
``ranks``              1          MPI ranks; above 1 the worker runs under ``mpirun -np N``
``mpirun``             None       MPI launcher (None: the ``mpirun`` beside this Python, i.e.
                                  the one of the ``lammps[mpi]`` wheel's MPICH)
``mpi_args``           ""         extra launcher arguments, e.g. ``"-f hosts"`` (split like a
                                  shell line)
``dt_safety``          0.2        time step = dt_safety * min_i sqrt(m_i / k_max),
                                  k_max = max(Kn, Ks, Kw), as numba
``dt``                 None       explicit time step, s (overrides ``dt_safety``)
``skin``               0.3        LAMMPS neighbour skin as a fraction of the mean radius
                                  (speed only)
``servo_gain``         0.5        fraction of a wall's force error closed per step through
                                  the springs of its own contacts (PFC servo, as numba)
``servo_vmax``         0.01       largest servo wall speed, mean radii per contact time
``check_every``        200        steps between equilibrium checks
``eq_stress_tol``      1e-4       test re-equilibration: relative wall-stress tolerance
``eq_unbalanced_tol``  1e-5       test re-equilibration: unbalanced-force ratio
``eq_min_steps``       1000       test re-equilibration: minimum steps
``eq_max_steps``       400000     test re-equilibration step budget
``ramp_time``          50         retest at another Kn: Kn and Kw ramped geometrically over
                                  ramp_time * (L / 2 r_mean) contact times per e-fold
``load_time``          40         default loading duration, (L / 2 r_mean) contact times
``samples``            60         stress-strain samples per branch
``timeout``            None       seconds a worker may run in all (None: no limit)
``stall_timeout``      900        seconds without a progress report before the worker is
                                  killed (a hung MPI job becomes an error, not a hang)
``keep``               False      keep the job directory (data file, LAMMPS log) after the run
``workdir``            None       where job directories are made (None: the system temp dir)
=====================  =========  ===========================================================
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..errors import SetupError, check_positive, check_range
from ..procedure_options import PROCEDURE_DEFAULTS, check_procedure

DEFAULTS: dict[str, Any] = {
    "ranks": 1,
    "mpirun": None,
    "mpi_args": "",
    **PROCEDURE_DEFAULTS,  # the paper's procedure, as in the numba engine: same meaning and defaults
    "skin": 0.3,
    "timeout": None,
    "stall_timeout": 900.0,
    "keep": False,
    "workdir": None,
}

_INTS = ("ranks", "check_every", "eq_min_steps", "eq_max_steps", "samples")


def _as_bool(name: str, v: Any) -> bool:
    if isinstance(v, bool):
        return v
    if isinstance(v, str) and v.lower() in ("1", "true", "yes", "on", "0", "false", "no", "off"):
        return v.lower() in ("1", "true", "yes", "on")
    if isinstance(v, (int, float)) and v in (0, 1):
        return bool(v)
    raise SetupError(f"{name} = {v!r} must be true or false")


def resolve(options: Mapping[str, Any] | None) -> dict[str, Any]:
    """Defaults updated by ``options``, validated; unknown names are an error listing the valid ones."""
    opts = dict(DEFAULTS)
    for k, v in dict(options or {}).items():
        if k not in DEFAULTS:
            raise SetupError(f"lammps engine option {k!r} is unknown; valid options: {', '.join(DEFAULTS)}")
        opts[k] = v
    check_range("ranks", opts["ranks"], 1, 1_000_000)
    check_procedure(opts)
    if opts["dt"] is not None:
        opts["dt"] = float(opts["dt"])
    check_range("skin", opts["skin"], 1e-3, 2.0)
    for k in _INTS:
        if float(opts[k]) != int(float(opts[k])):
            raise SetupError(f"{k} = {opts[k]!r} must be an integer")
        opts[k] = int(float(opts[k]))
    for k in ("timeout", "stall_timeout"):
        if opts[k] is not None:
            opts[k] = check_positive(k, opts[k])
    opts["keep"] = _as_bool("keep", opts["keep"])
    opts["mpi_args"] = str(opts["mpi_args"] or "")
    return opts
