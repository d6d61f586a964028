"""``NumbaDEM``: the in-house DEM engine (2D discs, 3D spheres) behind the simulator interface.

What it does with a packing (Section 3.1-3.2 of Qu et al. 2019):

1. ``make_packing``: a random non-overlapping cloud (:mod:`simulators.generate`) compacted isotropically by
   servo walls at the spec's stiffnesses and *initial* friction (:func:`.procedures.equilibrate`).
2. ``run_tests``: the test's Kn, Ks, friction, damping and wall stiffness are set on the particles
   and on every existing contact (normal forces follow ``Kn * overlap`` at once; stored shear
   springs keep their force, capped at the new ``mu Fn``; the new Ks acts on increments); the
   packing is brought back to equilibrium under the confining stress with all walls servo-held;
   then each small-strain test (:func:`.procedures.load`) from a copy of that one equilibrated
   state.

Prestress is kept throughout: the test starts from the stressed state, the confining walls keep
their stress (``constant_stress``: force = stress x current face area), and the recorded axial
stress is the total wall stress (confining stress included); slopes are d(stress)/d(strain).
"""

from __future__ import annotations

import dataclasses
import logging
import time


from ..contacts import packing_stats
from ..generate import random_assembly
from ..interface import Simulator
from ..labtests import LabTest
from ..packing import Packing
from ..results import TestOutcome
from ..spec import PackingSpec, ProgressFn, TestParams
from . import procedures, warmup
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
    #: measured (docs/dem.md): 1481 B of state per sphere at 1e6, 2.17 GiB for the whole process;
    #: the two tests of a packing hold the equilibrated state twice (one copy per test)
    bytes_per_particle = {2: 2200.0, 3: 3300.0}
    base_bytes = 0.4 * 2**30

    def check_options(self, options) -> None:
        resolve(options)

    def make_packing(self, spec: PackingSpec, progress: ProgressFn | None = None) -> Packing:
        self.check_dim(spec.dim)
        self.check_memory(spec.n, spec.dim)
        opts = resolve(spec.options)
        warmup.ahead(spec.dim)  # a cold cache: the step loop compiles on the other core meanwhile
        return self._make_packing(spec, opts, progress)

    def _make_packing(self, spec: PackingSpec, opts: dict, progress: ProgressFn | None) -> Packing:
        t0 = time.perf_counter()
        x, r, box = random_assembly(spec)
        state = DEMState(x, r, box, spec.material, opts)
        warmup.settle(spec.dim)  # the step loop comes next: load the background compile's, if one runs
        steps = procedures.compact(
            state, spec.stress, spec.stress_tolerance, spec.unbalanced_tolerance, spec.max_steps,
            opts["check_every"], opts["compaction"], progress)
        ub, ke = state.balance()
        meta = {"engine": self.name, "engine_version": self.version, "seed": int(spec.seed),
                "initial_friction": float(spec.material.friction), "steps": int(steps),
                "dt": state.dt, "unbalanced": ub, "wall_time": time.perf_counter() - t0,
                "radius": {"kind": spec.radius.kind, "rmin": spec.radius.rmin, "rmax": spec.radius.rmax},
                "options": {k: v for k, v in opts.items() if v is not None}}
        log.info("compacted %d particles in %d steps (dt %.3g s)", spec.n, steps, state.dt)
        return state.to_packing(spec.stress, meta)

    def _run_tests(self, packing: Packing, tests: tuple[LabTest, ...], params: TestParams,
                   progress: ProgressFn | None) -> dict[str, TestOutcome]:
        """Ramp the stiffnesses and re-equilibrate once, then run each test from a copy of that state.

        The state is deterministic, so each test starts bitwise where a separate ramp and
        re-equilibration would have brought it; the shared stage is counted in the first test's
        steps and time.
        """
        opts = resolve(params.options)
        warmup.ahead(packing.dim)
        t0 = time.perf_counter()
        stress = packing.stress if params.stress is None else float(params.stress)
        material = params.material(packing.material)
        old = packing.material
        start_mat = material.replace(kn=old.kn, ks=old.ks, wall_kn=old.kw)
        state = DEMState.from_packing(packing, start_mat, opts)
        warmup.settle(packing.dim)
        label = tests[0].name if len(tests) == 1 else "tests"
        ramp_steps = procedures.ramp_stiffness(state, material, stress, opts["ramp_time"],
                                               f"{label} stiffness ramp", progress,
                                               stress_from=packing.stress)
        eq_steps = procedures.equilibrate(
            state, stress, opts["eq_stress_tol"], opts["eq_unbalanced_tol"], opts["eq_max_steps"],
            opts["check_every"], f"{label} equilibrium", progress, min_steps=opts["eq_min_steps"])
        start = state.to_packing(stress, dict(packing.meta), material)
        contacts = state.contact_list()
        stats = packing_stats(start, contacts)
        rate = params.strain_rate or procedures.default_strain_rate(state, params.strain, opts["load_time"])
        shared = {"ramp_steps": int(ramp_steps), "equilibrium_steps": int(eq_steps)}
        out = {}
        for k, test in enumerate(tests):
            run = state.copy() if k < len(tests) - 1 else state
            cv = procedures.load(run, test, stress, params.strain, rate, params.unload, opts["samples"],
                                 progress)
            before = shared if k == 0 else {"ramp_steps": 0, "equilibrium_steps": 0}
            steps = before["ramp_steps"] + before["equilibrium_steps"] + cv.steps
            ub, ke = run.balance()
            out[test.name] = TestOutcome(
                curves=dataclasses.replace(cv, steps=int(steps)), stats=stats, contacts=contacts,
                wall_time=time.perf_counter() - t0,
                extra={"dt": run.dt, **before, "loading_steps": int(cv.steps),
                       "sliding_at_strain": int(run.sliding_at_peak), **run.governor.summary(),
                       "shared_equilibrium": k > 0,
                       "strain_rate": rate, "stress": stress, "rebuilds": int(run.rebuilds),
                       "unbalanced_end": ub, "kinetic_energy_end": ke})
            t0 = time.perf_counter()
        return out
