"""``LammpsDEM``: the paper's procedure and tests run inside LAMMPS, on one rank or many (MPI).

What it does with a packing (the numba engine's procedure, ``docs/dem.md``; ``docs/lammps.md``):

1. ``make_packing``: the numba engine's seeded random cloud (:func:`simulators.generate.random_assembly`,
   so one seed gives one initial cloud in both engines), compacted in LAMMPS by servo walls at
   the spec's stiffnesses and *initial* friction.
2. ``run_tests``: the test material is set (Ks, friction, damping at once; Kn and Kw ramped if
   they change), the packing is brought back to equilibrium under the confining stress *once*,
   that state is saved (a LAMMPS restart file: shear histories included) and every test runs
   from it. A packing's stored tangential springs are written into LAMMPS first, by one short
   primed step (:mod:`.history`: LAMMPS has no command to set a contact's history).

LAMMPS itself runs in a worker process (:mod:`.job`, :mod:`.worker`): a crash, lost atoms or an
MPI failure becomes a named :class:`~simulators.errors.RunError`, never a hang.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import logging
import time

import numpy as np

from ..contacts import ContactList, packing_stats
from ..interface import Simulator
from ..labtests import LabTest
from ..packing import Material, Packing
from ..results import Curves, TestOutcome
from ..spec import TESTS, PackingSpec, ProgressFn, TestParams
from .errors import INSTALL_HINT, LammpsNotInstalledError
from .history import priming_velocities, spring_error
from .job import JobResult, run_job
from .options import resolve

if importlib.util.find_spec("lammps") is None:
    raise LammpsNotInstalledError(f"the lammps Python module is not installed: {INSTALL_HINT}", name="lammps")

log = logging.getLogger(__name__)

ENGINE_VERSION = "1.0"


def lammps_wheel_version() -> str:
    """Version of the installed ``lammps`` distribution (e.g. ``2025.7.22.4.0``)."""
    try:
        return importlib.metadata.version("lammps")
    except importlib.metadata.PackageNotFoundError:  # a LAMMPS built by hand
        return "unknown"


def _dt(opts: dict, mass_min: float, kn: float, ks: float, kw: float) -> float:
    if opts["dt"] is not None:
        return float(opts["dt"])
    return float(opts["dt_safety"]) * float(np.sqrt(mass_min / max(kn, ks, kw)))


def _law(m: Material, opts: dict, masses: np.ndarray, r_mean: float) -> dict:
    """The worker's contact law: stiffnesses, friction, damping, time step, servo speed cap (numba's)."""
    vmax = float(opts["servo_vmax"]) * r_mean / float(np.sqrt(np.median(masses) / m.kn))
    return {"kn": float(m.kn), "ks": float(m.ks), "mu": float(m.friction), "kw": float(m.kw),
            "damping": float(m.damping), "dt": _dt(opts, float(masses.min()), m.kn, m.ks, m.kw), "vmax": vmax}


def _masses(dim: int, radii: np.ndarray, density: float) -> np.ndarray:
    return density * (np.pi * radii**2 if dim == 2 else 4.0 / 3.0 * np.pi * radii**3)


def _job(kind: str, dim: int, radii: np.ndarray, density: float, box: np.ndarray, opts: dict, law: dict) -> dict:
    m = _masses(dim, radii, density)
    return {"kind": kind, "dim": dim, "n": len(radii), "density": float(density),
            "r_mean": float(radii.mean()), "r_max": float(radii.max()), "mass_min": float(m.min()),
            "mass_median": float(np.median(m)), "walls": np.asarray(box, float).tolist(),
            "options": opts, "law": law}


def contact_list(dim: int, x: np.ndarray, raw: dict) -> ContactList:
    """Touching pairs of a worker snapshot as a :class:`ContactList` (``i < j``, sorted)."""
    ids = np.asarray(raw["ids"], np.int64).reshape(-1, 2) - 1
    fn, ft = np.asarray(raw["fn"], float), np.asarray(raw["ft"], float).reshape(-1, 3)
    keep = fn > 0
    ids, fn, ft = ids[keep], fn[keep], ft[keep]
    i, j = ids.min(axis=1), ids.max(axis=1)
    # ft is the tangential force on the pair's first atom; ContactList holds the force on j
    shear = np.where((ids[:, 0] == i)[:, None], -ft, ft)[:, :dim]
    _, first = np.unique(i * (len(x) + 1) + j, return_index=True)  # sorted by (i, j), each pair once
    i, j, fn, shear = i[first], j[first], fn[first], shear[first]
    return ContactList(i=i, j=j, branch=x[j] - x[i], normal_force=fn, shear_force=np.ascontiguousarray(shear))


def packing_from(res: JobResult, label: str, dim: int, material: Material, stress: float,
                 meta: dict) -> tuple[Packing, ContactList]:
    """The snapshot ``label`` of a finished job as a :class:`Packing` (contacts and walls included)."""
    st = res.states[label]
    x = np.ascontiguousarray(st["x"][:, :dim])
    r = np.asarray(st["radius"], float)
    box = np.asarray(st["walls"], float).reshape(dim, 2)
    c = contact_list(dim, x, res.contacts[label])
    pairs = [np.stack([c.i, c.j], axis=1)]
    shear = [c.shear_force]
    for a in range(dim):
        for s in range(2):
            gap = (x[:, a] - box[a, 0]) if s == 0 else (box[a, 1] - x[:, a])
            idx = np.flatnonzero(r - gap > 0)
            pairs.append(np.stack([idx, np.full(len(idx), -1 - (2 * a + s))], axis=1))
            shear.append(np.zeros((len(idx), dim)))
    spins = st["omega"][:, 2:3] if dim == 2 else st["omega"]
    p = Packing(positions=x, radii=r, box=box, material=material, stress=stress,
                velocities=st["v"][:, :dim], spins=spins, contact_pairs=np.concatenate(pairs).astype(np.int64),
                contact_shear=np.concatenate(shear), meta=meta)
    return p, c


class LammpsDEM(Simulator):
    """LAMMPS granular DEM (``pair_style granular``, servo walls, Cundall damping); options: :mod:`.options`."""

    name = "lammps"
    version = ENGINE_VERSION
    dims = (2, 3)
    tests = TESTS
    can_pack = True
    #: measured: 0.23 GiB peak resident on the larger of 2 ranks for 1e5 spheres, both tests
    #: (``benchmarks/bench_lammps.py --big``, docs/lammps.md), about 5 kB per sphere over both
    #: ranks; the python parent on top
    bytes_per_particle = {2: 3000.0, 3: 5000.0}
    base_bytes = 0.5 * 2**30

    @classmethod
    def describe(cls) -> dict:
        """The declaration, with the installed LAMMPS wheel's version."""
        return {**super().describe(), "lammps": lammps_wheel_version()}

    # ------------------------------------------------------------------ packing
    def check_options(self, options) -> None:
        resolve(options)

    def make_packing(self, spec: PackingSpec, progress: ProgressFn | None = None) -> Packing:
        self.check_dim(spec.dim)
        opts = resolve(spec.options)
        from ..generate import random_assembly

        t0 = time.perf_counter()
        x, r, box = random_assembly(spec)
        mat = spec.material
        law = _law(mat, opts, _masses(spec.dim, r, mat.density), float(r.mean()))
        job = _job("pack", spec.dim, r, mat.density, box, opts, law)
        job.update(stress=float(spec.stress), stress_tol=float(spec.stress_tolerance),
                   unbalanced_tol=float(spec.unbalanced_tolerance), max_steps=int(spec.max_steps))
        cloud = Packing(positions=x, radii=r, box=box, material=mat, stress=spec.stress)
        res = run_job(job, cloud, progress)
        out = res.result
        meta = {"engine": self.name, "engine_version": self.version, "seed": int(spec.seed),
                "initial_friction": float(mat.friction), "steps": int(out["steps"]), "dt": law["dt"],
                "unbalanced": float(out["unbalanced"]), "wall_time": time.perf_counter() - t0,
                "radius": {"kind": spec.radius.kind, "rmin": spec.radius.rmin, "rmax": spec.radius.rmax},
                "options": {k: v for k, v in opts.items() if v is not None},
                "lammps_version": int(out["lammps_version"]), "lammps": lammps_wheel_version(),
                "ranks": int(out["ranks"])}
        log.info("LAMMPS compacted %d particles in %d steps on %d ranks", spec.n, out["steps"], out["ranks"])
        p, _ = packing_from(res, "packed", spec.dim, mat, spec.stress, meta)
        return p

    # ------------------------------------------------------------------ tests
    def _run_tests(self, packing: Packing, tests: tuple[LabTest, ...], params: TestParams,
                   progress: ProgressFn | None) -> dict[str, TestOutcome]:
        """Ramp and re-equilibrate once in LAMMPS, save that state, run every test from it.

        The shared stage is counted in the first test's steps and time (as numba does).
        """
        opts = resolve(params.options)
        t0 = time.perf_counter()
        dim = packing.dim
        stress = packing.stress if params.stress is None else float(params.stress)
        material = params.material(packing.material)
        old = packing.material
        masses = _masses(dim, packing.radii, material.density)
        target = _law(material, opts, masses, float(packing.radii.mean()))
        # numba's start: the packing's Kn, Ks, Kw set the first time step (Ks acts on increments only)
        start = dict(target, kn=float(old.kn), kw=float(old.kw),
                     dt=_dt(opts, float(masses.min()), old.kn, old.ks, old.kw))
        job = _job("tests", dim, packing.radii, material.density, packing.box, opts, start)
        job.update(target=target, stress=stress, stress_from=float(packing.stress), strain=float(params.strain),
                   rate=None if params.strain_rate is None else float(params.strain_rate),
                   unload=bool(params.unload), tests=[{"name": t.name, "lateral": t.lateral} for t in tests])
        arrays, note = {}, "none stored"
        dt_prime = 1e-3 * float(np.sqrt(masses.min() / old.kn))  # a thousandth of a contact time
        prime = priming_velocities(packing, float(material.ks), dt_prime)
        if prime is not None:
            v, w, resid = prime
            if resid <= 1e-6:
                arrays["priming"] = {"v": v, "omega": w, "dt": dt_prime}
            else:
                note = f"zero at start (the priming system was not solvable: residual {resid:.1e})"
                log.warning("lammps: the packing's tangential springs cannot be carried in (residual %.1e); "
                            "they start at zero", resid)
        res = run_job(job, packing.replace(material=material), progress, arrays)
        out = res.result
        total = time.perf_counter() - t0
        start_p, contacts = packing_from(res, "start", dim, material, stress, dict(packing.meta))
        if "primed" in res.states:
            _, primed = packing_from(res, "primed", dim, material, stress, {})
            err, lost, springs = spring_error(packing, primed)
            note = (f"carried in (largest error {err:.1e} of the largest spring; {lost} of {springs} springs on "
                    "contacts LAMMPS does not see touching)")
            if err > 5e-2 or lost > 0.01 * springs:
                log.warning("lammps: the packing's tangential springs were carried in with an error of %.1e, "
                            "%d of %d lost", err, lost, springs)
        stats = packing_stats(start_p, contacts)
        overhead = max(total - out["shared_time"] - sum(out["test_time"].values()), 0.0)
        common = {"dt": target["dt"], "strain_rate": float(out["rate"]), "stress": stress,
                  "lammps_version": int(out["lammps_version"]), "lammps": lammps_wheel_version(),
                  "ranks": int(out["ranks"]), "unbalanced_start": float(out["unbalanced_start"]),
                  "shear_history": note}
        outcomes = {}
        for k, t in enumerate(tests):
            cv = out["curves"][t.name]
            ramp, eq = (out["ramp_steps"], out["equilibrium_steps"]) if k == 0 else (0, 0)
            curves = Curves(axial_strain=np.asarray(cv["axial_strain"]), axial_stress=np.asarray(cv["axial_stress"]),
                            lateral_strain=np.asarray(cv["lateral_strain"]),
                            lateral_stress=np.asarray(cv["lateral_stress"]), n_loading=int(cv["n_loading"]),
                            steps=int(ramp + eq + cv["steps"]))
            wall = out["test_time"][t.name] + ((out["shared_time"] + overhead) if k == 0 else 0.0)
            outcomes[t.name] = TestOutcome(
                curves=curves, stats=stats, contacts=contacts, wall_time=wall,
                extra={**common, "ramp_steps": int(ramp), "equilibrium_steps": int(eq),
                       "loading_steps": int(cv["steps"]), "shared_equilibrium": k > 0,
                       "lammps_wall_time": float(out["wall_time"]) if k == 0 else 0.0})
        return outcomes


def trajectory(packing: Packing, nsteps: int, record_every: int = 1, options: dict | None = None,
               progress: ProgressFn | None = None) -> dict[str, np.ndarray]:
    """Run ``packing`` in LAMMPS for ``nsteps`` steps between fixed walls, with its own material.

    The physics tests' entry (two-body collisions, sliding): no servo, no test. Returns
    ``x``, ``v``, ``omega`` of shape (nsteps // record_every, N, 3) after every ``record_every``
    steps (LAMMPS full-step velocities), and ``dt``.
    """
    opts = resolve(options)
    masses = _masses(packing.dim, packing.radii, packing.material.density)
    law = _law(packing.material, opts, masses, float(packing.radii.mean()))
    job = _job("free", packing.dim, packing.radii, packing.material.density, packing.box, opts, law)
    job.update(nsteps=int(nsteps), record_every=int(record_every))
    res = run_job(job, packing, progress)
    return {**res.trajectory, "dt": law["dt"]}
