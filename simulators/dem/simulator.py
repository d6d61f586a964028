"""``NumbaDEM``: the in-house DEM engine (2D discs, 3D spheres) behind the simulator interface.

What it does with a packing (Section 3.1-3.2 of Qu et al. 2019):

1. ``make_packing``: a random non-overlapping cloud (:mod:`.generate`) compacted isotropically by
   servo walls at the spec's stiffnesses and *initial* friction (:func:`.procedures.equilibrate`).
2. ``run_test``: the test's Kn, Ks, friction, damping and wall stiffness are set on the particles
   and on every existing contact (normal forces follow ``Kn * overlap`` at once; stored shear
   springs keep their force, capped at the new ``mu Fn``; the new Ks acts on increments); the
   packing is brought back to equilibrium under the confining stress with all walls servo-held;
   then the small-strain test (:func:`.procedures.load`).

Prestress is kept throughout: the test starts from the stressed state, the confining walls keep
their stress (``constant_stress``: force = stress x current face area), and the recorded axial
stress is the total wall stress (confining stress included); slopes are d(stress)/d(strain).
"""

from __future__ import annotations

import logging
import time

import numpy as np

from ..contacts import packing_stats
from ..errors import SetupError
from ..interface import Simulator
from ..packing import Packing
from ..results import TestResult, branch_slopes
from ..spec import PackingSpec, ProgressFn, TestParams
from . import generate, procedures
from .options import resolve
from .state import DEMState

log = logging.getLogger(__name__)

ENGINE_VERSION = "1.0"


class NumbaDEM(Simulator):
    """Numba DEM with linear contacts, local damping and servo walls (options: :mod:`.options`)."""

    name = "numba"
    version = ENGINE_VERSION
    dims = (2, 3)
    tests = ("constant_stress", "fixed_lateral")
    can_pack = True

    def make_packing(self, spec: PackingSpec, progress: ProgressFn | None = None) -> Packing:
        self.check_dim(spec.dim)
        opts = resolve(spec.options)
        return self._make_packing(spec, opts, progress)

    def _make_packing(self, spec: PackingSpec, opts: dict, progress: ProgressFn | None) -> Packing:
        t0 = time.perf_counter()
        x, r, box = generate.random_assembly(spec)
        state = DEMState(x, r, box, spec.material, opts)
        steps = procedures.equilibrate(
            state, spec.stress, spec.stress_tolerance, spec.unbalanced_tolerance, spec.max_steps,
            opts["check_every"], "compaction", progress)
        ub, ke = state.balance()
        meta = {"engine": self.name, "engine_version": self.version, "seed": int(spec.seed),
                "initial_friction": float(spec.material.friction), "steps": int(steps),
                "dt": state.dt, "unbalanced": ub, "wall_time": time.perf_counter() - t0,
                "radius": {"kind": spec.radius.kind, "rmin": spec.radius.rmin, "rmax": spec.radius.rmax},
                "options": {k: v for k, v in opts.items() if v is not None}}
        log.info("compacted %d particles in %d steps (dt %.3g s)", spec.n, steps, state.dt)
        return state.to_packing(spec.stress, meta)

    def run_test(self, packing: Packing, test: str, params: TestParams,
                 progress: ProgressFn | None = None) -> TestResult:
        self.check_dim(packing.dim)
        self.check_test(test)
        if not isinstance(packing, Packing):
            raise SetupError(f"packing must be a Packing, got {type(packing).__name__}")
        opts = resolve(params.options)
        return self._run_test(packing, test, params, opts, progress)

    def _run_test(self, packing: Packing, test: str, params: TestParams, opts: dict,
                  progress: ProgressFn | None) -> TestResult:
        t0 = time.perf_counter()
        stress = packing.stress if params.stress is None else float(params.stress)
        material = params.material(packing.material)
        old = packing.material
        start_mat = material.replace(kn=old.kn, ks=old.ks, wall_kn=old.kw)
        state = DEMState.from_packing(packing, start_mat, opts)
        ramp_steps = procedures.ramp_stiffness(state, material, stress, opts["ramp_time"],
                                               f"{test} stiffness ramp", progress,
                                               stress_from=packing.stress)
        eq_steps = procedures.equilibrate(
            state, stress, opts["eq_stress_tol"], opts["eq_unbalanced_tol"], opts["eq_max_steps"],
            opts["check_every"], f"{test} equilibrium", progress, min_steps=opts["eq_min_steps"])
        start = state.to_packing(stress, dict(packing.meta), material)
        contacts = state.contact_list()
        stats = packing_stats(start, contacts)
        rate = params.strain_rate or procedures.default_strain_rate(state, params.strain, opts["load_time"])
        cv = procedures.load(state, test, stress, params.strain, rate, params.unload, opts["samples"],
                             progress)
        nl = cv.n_loading
        slope, lat, su, ret = branch_slopes(cv.axial_strain, cv.axial_stress, cv.lateral_strain, nl,
                                            params.unload)
        ub, ke = state.balance()
        return TestResult(
            test=test, dim=packing.dim, axial_strain=cv.axial_strain, axial_stress=cv.axial_stress,
            lateral_strain=cv.lateral_strain, lateral_stress=cv.lateral_stress, n_loading=nl,
            slope=slope, lateral_ratio=float(lat), slope_unload=su, returned=ret, stats=stats,
            contacts=contacts, steps=int(ramp_steps + eq_steps + cv.steps),
            wall_time=time.perf_counter() - t0,
            engine=self.name,
            extra={"dt": state.dt, "equilibrium_steps": int(eq_steps), "ramp_steps": int(ramp_steps),
                   "loading_steps": int(cv.steps),
                   "strain_rate": rate, "stress": stress, "rebuilds": int(state.rebuilds),
                   "unbalanced_end": ub, "kinetic_energy_end": ke})
