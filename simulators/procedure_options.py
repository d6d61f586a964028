"""The paper's procedure as engine options: servo walls, equilibrium criteria, stiffness ramp, loading.

Every engine that runs the procedure of Section 3.1-3.2 (the numba engine, LAMMPS) takes these
options with the same meaning and defaults, so one set of tolerances gives the same procedure in
each; each engine adds its own options beside them (``simulators/dem/options.py``,
``simulators/lammps/options.py``).

=====================  =========  ===========================================================
option                 default    meaning
=====================  =========  ===========================================================
``dt_safety``          0.2        time step = dt_safety * min_i sqrt(m_i / k_max),
                                  k_max = max(Kn, Ks, Kw)
``dt``                 None       explicit time step, s (overrides ``dt_safety``)
``servo_gain``         0.5        fraction of a wall's force error closed per step (PFC's alpha)
``servo_vmax``         0.01       largest servo wall speed, in mean radii per contact time
                                  sqrt(m/Kn)
``check_every``        200        steps between convergence checks
``eq_stress_tol``      1e-4       test re-equilibration: relative wall-stress tolerance
``eq_unbalanced_tol``  1e-5       test re-equilibration: unbalanced-force ratio
``eq_min_steps``       1000       test re-equilibration: minimum steps
``eq_max_steps``       400000     test re-equilibration step budget
``ramp_time``          50         retest with other stiffnesses: Kn and Kw are ramped
                                  geometrically over ramp_time * (L / 2 r_mean) contact times
                                  per e-fold of change
``load_time``          40         default loading duration in units of (box side / 2 r_mean)
                                  contact times; sets the default strain rate
``samples``            60         stress-strain samples per branch
=====================  =========  ===========================================================
"""

from __future__ import annotations

from typing import Any

from .errors import check_positive, check_range

#: The procedure's options and their defaults, in the order the engines list them.
PROCEDURE_DEFAULTS: dict[str, Any] = {
    "dt_safety": 0.2,
    "dt": None,
    "servo_gain": 0.5,
    "servo_vmax": 0.01,
    "check_every": 200,
    "eq_stress_tol": 1e-4,
    "eq_unbalanced_tol": 1e-5,
    "eq_min_steps": 1000,
    "eq_max_steps": 400_000,
    "ramp_time": 50.0,
    "load_time": 40.0,
    "samples": 60,
}

#: Names of the procedure's options.
PROCEDURE_KEYS = tuple(PROCEDURE_DEFAULTS)


def check_procedure(opts: dict[str, Any]) -> None:
    """Range checks of the :data:`PROCEDURE_KEYS` in ``opts`` (raise :class:`SetupError` by name)."""
    check_range("dt_safety", opts["dt_safety"], 1e-6, 10.0)
    if opts["dt"] is not None:
        check_positive("dt", opts["dt"])
    check_range("servo_gain", opts["servo_gain"], 1e-4, 1.0)
    check_positive("servo_vmax", opts["servo_vmax"])
    check_range("check_every", opts["check_every"], 1, 1e7)
    check_positive("eq_stress_tol", opts["eq_stress_tol"])
    check_positive("eq_unbalanced_tol", opts["eq_unbalanced_tol"])
    check_range("eq_max_steps", opts["eq_max_steps"], 1, 1e10)
    check_range("eq_min_steps", opts["eq_min_steps"], 0, 1e10)
    check_positive("load_time", opts["load_time"])
    check_positive("ramp_time", opts["ramp_time"])
    check_range("samples", opts["samples"], 4, 100000)
