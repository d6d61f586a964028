"""Engine options of the numba DEM (``spec.options`` / ``params.options``) and their defaults.

The options of the paper's procedure (``dt_safety``, ``dt``, ``servo_*``, ``check_every``,
``eq_*``, ``ramp_time``, ``load_time``, ``samples``) are :mod:`simulators.procedure_options`'s,
shared with the LAMMPS engine; the others are this engine's own.

=====================  =========  ===========================================================
option                 default    meaning
=====================  =========  ===========================================================
``dt_safety``          0.2        time step = dt_safety * min_i sqrt(m_i / k_max),
                                  k_max = max(Kn, Ks, Kw); the two-body stability limit is
                                  sqrt(2) in these units
``dt``                 None       explicit time step, s (overrides ``dt_safety``)
``mass_scale``         1.0        multiply every mass and inertia by this factor (quasi-static
                                  runs only: it slows the dynamics, not the statics)
``neighbour``          "cells"    Verlet list builder: numba ``"cells"`` or scipy ``"kdtree"`` (the cell
                                  list measured 2.5-4x faster at 2k-32k particles, 2D and
                                  3D; both give the same list)
``skin``               0.1        Verlet skin as a fraction of the mean radius: the floor of the
                                  base skin, which grows with a flow, and of the particles' own
                                  half skins x2 (``state.DEMState._list_due``; speed only: the
                                  results are bitwise the same for any skins)
``compaction``         "walls"    how ``make_packing`` compacts: ``"walls"`` (the servo walls push
                                  the cloud in) or ``"affine"`` (first the particles are carried
                                  with the walls, so the whole cloud densifies at once; then the
                                  walls alone: :func:`.procedures.compact`; faster for large N)
``threads``            None       numba threads (None: 1 below 4000 particles, else numba's
                                  default, switched to 1 and back as measured step times say,
                                  see :mod:`.threads`); results are bitwise the same for any
                                  count
``servo_gain``         0.5        fraction of a wall's force error closed per step (PFC's alpha)
``servo_vmax``         0.01       largest servo wall speed, in mean radii per contact time
                                  sqrt(m/Kn)
``check_every``        200        steps between convergence checks (fixed: results do not
                                  depend on wall-clock timing)
``eq_stress_tol``      1e-4       test re-equilibration: relative wall-stress tolerance
``eq_unbalanced_tol``  1e-5       test re-equilibration: unbalanced-force ratio (tight, so that
                                  where the step count changes between two Kn, Ks the results
                                  jump by little: ~1e-3 of the slope at 1e-4/1e-5 on 200 discs)
``eq_min_steps``       1000       test re-equilibration: minimum steps
``eq_max_steps``       400000     test re-equilibration step budget
``ramp_time``          50         retest with other stiffnesses: Kn and Kw are ramped
                                  geometrically over ramp_time * (L / 2 r_mean) contact times
                                  per e-fold of change, walls servo-held (quasi-static)
``load_time``          40         default loading duration in units of (box side / 2 r_mean)
                                  contact times; sets the default strain rate
``samples``            60         stress-strain samples per branch
=====================  =========  ===========================================================
"""

from __future__ import annotations

from typing import Any, Mapping

from ..errors import SetupError, check_range
from ..procedure_options import PROCEDURE_DEFAULTS, check_procedure

#: Every option with its default, the paper's procedure's (:mod:`simulators.procedure_options`,
#: shared with the LAMMPS engine) and this engine's own, in this order (how they are listed and
#: stored in a packing's meta).
DEFAULTS: dict[str, Any] = {
    "dt_safety": PROCEDURE_DEFAULTS["dt_safety"],
    "dt": PROCEDURE_DEFAULTS["dt"],
    "mass_scale": 1.0,
    "neighbour": "cells",
    "skin": 0.1,
    "compaction": "walls",
    "threads": None,
    **{k: v for k, v in PROCEDURE_DEFAULTS.items() if k not in ("dt_safety", "dt")},
}


def resolve(options: Mapping[str, Any] | None) -> dict[str, Any]:
    """Defaults updated by ``options``, validated; unknown names are an error listing the valid ones."""
    opts = dict(DEFAULTS)
    for k, v in dict(options or {}).items():
        if k not in DEFAULTS:
            raise SetupError(f"numba engine option {k!r} is unknown; valid options: {', '.join(DEFAULTS)}")
        opts[k] = v
    check_procedure(opts)
    check_range("mass_scale", opts["mass_scale"], 1.0, 1e12)
    if opts["neighbour"] not in ("cells", "kdtree"):
        raise SetupError(f"neighbour = {opts['neighbour']!r} is unknown; valid: cells, kdtree")
    check_range("skin", opts["skin"], 1e-3, 2.0)
    if opts["compaction"] not in ("walls", "affine"):
        raise SetupError(f"compaction = {opts['compaction']!r} is unknown; valid: walls, affine")
    if opts["threads"] is not None:
        check_range("threads", opts["threads"], 1, 1024)
        opts["threads"] = int(opts["threads"])
    opts["check_every"] = int(opts["check_every"])
    opts["eq_min_steps"] = int(opts["eq_min_steps"])
    opts["eq_max_steps"] = int(opts["eq_max_steps"])
    opts["samples"] = int(opts["samples"])
    return opts
