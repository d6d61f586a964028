"""``PymunkDEM``: the 2D DEM engine built on pymunk, for independent cross-validation.

pymunk provides the bodies, the broad phase and the time integration (:mod:`.bodies`,
:mod:`.world`); the linear contact law, local damping and the servo walls are this package's own
(:mod:`.law`, :mod:`.servo`) and share no code with the numba engine (:mod:`simulators.dem`), so
that the two engines check each other. The procedure is the paper's (Section 3.1-3.2, Table 1):
random assembly from ``spec.seed``, isotropic servo compaction to ``spec.stress`` with the initial
friction, then, per test, the test stiffnesses and friction on particles and existing contacts,
re-equilibration under the confining stress and axial loading (:mod:`.procedure`).

Engine options (``PackingSpec.options`` / ``TestParams.options``)
-----------------------------------------------------------------
``dt_factor`` (0.2)
    Timestep = dt_factor * sqrt(m_min / max(Kn, Ks, Kw)).
``skin`` (0.2)
    Verlet skin as a fraction of the mean radius.
``servo_gain`` (0.5)
    Fraction of the wall-force error a servo wall removes per step.
``servo_max_step`` (2e-3)
    Largest servo wall displacement per step, as a fraction of the smallest radius.
``load_steps`` (10000)
    With ``strain_rate=None``: the loading to ``strain`` takes this many steps.
``samples`` (100)
    Samples recorded on the loading branch.
``equilibrium_tolerance`` (2e-3), ``equilibrium_unbalanced`` (1e-4), ``equilibrium_steps`` (200000)
    Re-equilibration before a test: wall-stress tolerance, unbalanced-force ratio, step budget.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Mapping

import numpy as np

from ..contacts import packing_stats
from ..errors import SetupError, check_positive
from ..interface import Simulator
from ..labtests import LabTest
from ..packing import Material, Packing, particle_volumes
from ..results import TestOutcome
from ..spec import PackingSpec, ProgressFn, TestParams
from .generate import random_assembly
from .law import critical_timestep
from .procedure import load, servo_to_stress
from .world import World

DEFAULTS: dict[str, float] = {
    "dt_factor": 0.2, "skin": 0.2, "servo_gain": 0.5, "servo_max_step": 2e-3,
    "load_steps": 10000, "samples": 100, "equilibrium_tolerance": 2e-3,
    "equilibrium_unbalanced": 1e-4, "equilibrium_steps": 200000,
}


def engine_options(options: Mapping[str, Any]) -> dict[str, float]:
    """``DEFAULTS`` updated with ``options``; unknown names and bad values raise :class:`SetupError`."""
    unknown = sorted(set(options) - set(DEFAULTS))
    if unknown:
        raise SetupError(f"unknown pymunk engine option(s) {', '.join(unknown)}; valid: {', '.join(DEFAULTS)}")
    out = dict(DEFAULTS)
    for k, v in options.items():
        out[k] = check_positive(k, v)
    if out["dt_factor"] > 0.7:
        raise SetupError(f"dt_factor = {out['dt_factor']!r} is outside the valid range (0, 0.7]")
    if out["servo_gain"] > 1.0:
        raise SetupError(f"servo_gain = {out['servo_gain']!r} is outside the valid range (0, 1]")
    return out


def timestep(radii: np.ndarray, material: Material, dt_factor: float) -> float:
    """Timestep of a run, s: ``dt_factor * sqrt(m_min / max(Kn, Ks, Kw))``."""
    masses = material.density * particle_volumes(radii, 2)
    return dt_factor * critical_timestep(masses, max(material.kn, material.ks, material.kw))


class PymunkDEM(Simulator):
    """2D discs in pymunk with the linear contact law, local damping and servo walls."""

    name = "pymunk"
    version = "0.1.0"
    dims = (2,)
    tests = ("constant_stress", "fixed_lateral")
    can_pack = True

    def check_options(self, options) -> None:
        engine_options(options)

    def make_packing(self, spec: PackingSpec, progress: ProgressFn | None = None) -> Packing:
        """Random cloud from ``spec.seed``, compacted isotropically to ``spec.stress``."""
        self.check_dim(spec.dim)
        opt = engine_options(spec.options)
        porosity = 0.6 if spec.initial_porosity is None else spec.initial_porosity
        if porosity < 0.47:
            raise SetupError(f"initial_porosity = {porosity!r} is outside the valid range [0.47, 0.95] of "
                             "the pymunk engine's random sequential addition")
        t0 = time.perf_counter()
        pos, radii, box = random_assembly(spec, porosity)
        mat = spec.material
        cloud = Packing(positions=pos, radii=radii, box=box, material=mat, stress=0.0)
        dt = timestep(radii, mat, opt["dt_factor"])
        world = World(cloud, mat, dt, opt["skin"] * float(radii.mean()))
        steps = servo_to_stress(world, spec.stress, spec.stress_tolerance, spec.unbalanced_tolerance,
                                spec.max_steps, opt["servo_gain"], opt["servo_max_step"] * float(radii.min()),
                                "compaction", progress)
        meta = {"engine": self.name, "engine_version": self.version, "seed": int(spec.seed),
                "initial_friction": float(mat.friction), "steps": int(steps), "dt": dt,
                "initial_porosity": porosity, "wall_time": time.perf_counter() - t0}
        return world.packing(spec.stress, meta)

    def _run_test(self, packing: Packing, test: LabTest, params: TestParams,
                  progress: ProgressFn | None) -> TestOutcome:
        """Re-equilibrate under the confining stress with the test material, then load axially."""
        opt = engine_options(params.options)
        t0 = time.perf_counter()
        mat = params.material(packing.material)
        stress = packing.stress if params.stress is None else float(params.stress)
        dt = timestep(packing.radii, mat, opt["dt_factor"])
        rate = params.strain / (opt["load_steps"] * dt) if params.strain_rate is None else params.strain_rate
        if rate * dt > params.strain / 10:
            raise SetupError(f"strain_rate = {rate!r} reaches strain = {params.strain!r} in under 10 steps of "
                             f"{dt:.3g} s; use a strain rate below {params.strain / (10 * dt):.3g} 1/s")
        max_step = opt["servo_max_step"] * float(packing.radii.min())
        world = World(packing, mat, dt, opt["skin"] * float(packing.radii.mean()))
        eq = servo_to_stress(world, stress, opt["equilibrium_tolerance"], opt["equilibrium_unbalanced"],
                             int(opt["equilibrium_steps"]), opt["servo_gain"], max_step, f"{test.name} equilibrium", progress)
        contacts = world.contacts()
        stats = packing_stats(world.packing(stress, {}), contacts)
        c = load(world, test, params.strain, rate, stress, params.unload, opt["servo_gain"], max_step,
                 int(opt["samples"]), progress)
        return TestOutcome(
            curves=dataclasses.replace(c, steps=eq + c.steps), stats=stats, contacts=contacts,
            wall_time=time.perf_counter() - t0,
            extra={"dt": dt, "strain_rate": rate, "equilibration_steps": eq, "loading_steps": c.steps,
                   "rebuilds": world.rebuilds, "confining_stress": stress})
