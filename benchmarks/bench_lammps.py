"""The LAMMPS engine against the numba engine: speed, wall time of evaluations, a large run (issue 13).

Prints one line of figures per case.

Cases
-----
* ``step``: ns per particle-step of the test step (the ``constant_stress`` loading: axial walls at
  constant speed, lateral walls servo-held every step, friction 1, Cundall/local damping 0.7) on
  the same dense packings (radii uniform 0.8-1.2 r, compacted by numba with friction 0.1 to
  1 MPa), N = 2k, 8k, 32k, 2D and 3D: numba on 1 and 2 threads, LAMMPS on 1 and 2 MPI ranks. Each
  engine runs both tests from one re-equilibration (loose tolerances here: the step is what is
  timed) and the second test, ``constant_stress``, is timed: numba's loading alone, LAMMPS's
  loading with its start from the restart file (a few ms). The loading is cut to about
  ``1e7 / N`` steps (at least 1500) by the strain rate; the rate changes no step's cost.
* ``eval``: wall time of one full evaluation (both tests, the engines' defaults: ramp-free
  retest, re-equilibration to 1e-4 / 1e-5, default rate, strain 5e-4) of paper case 1 (2D,
  1833 discs r = 0.1 m, compacted once by numba, seed 1) and of a 3D packing of 8k spheres, by
  numba (its default threads), LAMMPS 1 rank and LAMMPS 2 ranks, with E and nu.
* ``--big N``: instead, one 3D evaluation of N spheres (default 1e5) through LAMMPS on 2 ranks:
  wall time and the peak resident memory of each rank (``RUSAGE_CHILDREN``). The packing is a
  numba-compacted 3D packing of N / 12 spheres tiled 3 x 2 x 2 (the tiles' seams settle in the
  re-equilibration; tiling is only a way to have a large jammed packing in minutes). The
  ``step`` case tiles the same way above ``TILE_ABOVE`` particles (2 x 2 (x 2) tiles of N / 2**dim),
  then settles the tiled packing once with numba (:func:`settle`) so that both engines start
  from the same settled state. Each engine's figure is also printed as a ``#`` line when measured.

Usage: ``python benchmarks/bench_lammps.py [--quick | --sizes 2000 | --dims 3 | --no-eval | --big [N]]``
(``--quick``: N = 2k, 8k). The machine is shared: compare engines only within one run.
"""

from __future__ import annotations

import argparse
import math
import resource
import time

import numpy as np

from simulators.dem.simulator import NumbaDEM
from simulators.lammps.simulator import LammpsDEM, lammps_wheel_version
from simulators.measure import measure_elastic
from simulators.packing import Material, Packing
from simulators.spec import PackingSpec, RadiusSpec, TestParams

from _machine import cpu_model  # benchmarks/ is on the path when a script runs

LOOSE = {"eq_stress_tol": 1e-2, "eq_unbalanced_tol": 1e-3, "eq_min_steps": 200}


def dense_packing(dim: int, n: int, seed: int = 1) -> Packing:
    r = 0.1 if dim == 2 else 0.25
    spec = PackingSpec(dim=dim, n=n, radius=RadiusSpec("uniform", 0.8 * r, 1.2 * r), seed=seed,
                       material=Material(kn=1e8, ks=5e7, friction=0.1), stress_tolerance=0.05,
                       unbalanced_tolerance=1e-2)
    return NumbaDEM().make_packing(spec)


def timed_rate(p: Packing, strain: float, steps: int) -> float:
    """The strain rate that loads to ``strain`` in about ``steps`` steps (dt as both engines set it)."""
    dt = 0.2 * math.sqrt(float(p.masses.min()) / 1e8)
    return strain / (steps * dt)


def step_ns(sim, p: Packing, options: dict) -> tuple[float, int]:
    strain = 1e-4
    steps = max(int(1e7 / p.n), 1500)
    params = TestParams(kn=1e8, ks=5e7, strain=strain, strain_rate=timed_rate(p, strain, steps),
                        options={**LOOSE, **options})
    res = sim.run_tests(p, ("fixed_lateral", "constant_stress"), params)["constant_stress"]
    n = res.extra["loading_steps"]
    return 1e9 * res.wall_time / (n * p.n), n, res.extra.get("rebuilds")


#: above this N the ``step`` case tiles a packing of N / 2**dim particles 2 x 2 (x 2) instead of
#: compacting N (the seams settle in the re-equilibration; the step's cost is what is timed)
TILE_ABOVE = 40_000


def step_packing(dim: int, n: int) -> Packing:
    if n <= TILE_ABOVE:
        return dense_packing(dim, n)
    return settle(tile(dense_packing(dim, int(math.ceil(n / 2**dim))), (2,) * dim))


def settle(p: Packing) -> Packing:
    """``p`` brought to equilibrium by numba at its own stiffnesses and stress, to the ``LOOSE``
    tolerances: the seams of a tiled packing settle here once, not in each engine's
    re-equilibration (LAMMPS's took over 31 000 steps, 25 min, at 2D 128k without reaching them)."""
    from simulators.dem import procedures
    from simulators.dem.options import resolve
    from simulators.dem.state import DEMState

    opts = resolve({})
    state = DEMState.from_packing(p, p.material, opts)
    procedures.equilibrate(state, p.stress, LOOSE["eq_stress_tol"], LOOSE["eq_unbalanced_tol"], 400_000,
                           opts["check_every"], "settle", min_steps=LOOSE["eq_min_steps"])
    return state.to_packing(p.stress, dict(p.meta))


def step_case(dim: int, n: int) -> None:
    t = time.perf_counter()
    p = step_packing(dim, n)
    tp = time.perf_counter() - t
    figs = []
    builds = []
    for th in (1, 2):
        ns, steps, nb = step_ns(NumbaDEM(), p, {"threads": th})
        figs.append(f"numba {th}t {ns:6.1f}")
        builds.append(nb)
        print(f"#   dim {dim} N {p.n}: {figs[-1]} ns per particle-step", flush=True)
    for ranks in (1, 2):
        ns, steps, _ = step_ns(LammpsDEM(), p, {"ranks": ranks})
        figs.append(f"lammps {ranks}r {ns:6.1f}")
        print(f"#   dim {dim} N {p.n}: {figs[-1]} ns per particle-step", flush=True)
    ratios = (float(figs[2].split()[-1]) / float(figs[0].split()[-1]),
              float(figs[3].split()[-1]) / float(figs[1].split()[-1]))
    made = "tiled" if p.meta.get("tiled") else "made"
    print(f"step   dim {dim} N {p.n:6d}: " + ", ".join(figs) + f" ns per particle-step; lammps/numba "
          f"{ratios[0]:.1f}x (1 core), {ratios[1]:.1f}x (2 cores) ({steps} loading steps, numba list "
          f"builds {builds[0]}/{builds[1]}, porosity {p.porosity:.3f}, packing {made} in {tp:.1f} s)",
          flush=True)


def eval_case(label: str, p: Packing) -> None:
    figs = []
    for name, sim, opts in (("numba", NumbaDEM(), {}), ("lammps 1r", LammpsDEM(), {"ranks": 1}),
                            ("lammps 2r", LammpsDEM(), {"ranks": 2})):
        t = time.perf_counter()
        res = measure_elastic(sim, p, TestParams(kn=1e8, ks=5e7, options=opts), "paper")
        figs.append(f"{name} {time.perf_counter() - t:6.1f} s (E {res.E:.4g}, nu {res.nu:.4f})")
    print(f"eval   {label}: " + ", ".join(figs), flush=True)


def tile(p: Packing, reps: tuple[int, ...]) -> Packing:
    """``p`` repeated ``reps`` times along each axis (walls at the outer faces)."""
    L = p.lengths
    xs, rs = [], []
    for k in np.ndindex(*reps):
        xs.append(p.positions + np.array(k) * L)
        rs.append(p.radii)
    box = np.stack([p.box[:, 0], p.box[:, 0] + np.array(reps) * L], axis=1)
    return Packing(positions=np.concatenate(xs), radii=np.concatenate(rs), box=box, material=p.material,
                   stress=p.stress, meta={"tiled": list(reps)})


def big_case(n: int) -> None:
    t = time.perf_counter()
    base = dense_packing(3, int(math.ceil(n / 12)))
    p = tile(base, (3, 2, 2))
    tp = time.perf_counter() - t
    t = time.perf_counter()
    res = measure_elastic(LammpsDEM(), p, TestParams(kn=1e8, ks=5e7, options={"ranks": 2, "stall_timeout": 3600}),
                          "3d")
    tt = time.perf_counter() - t
    rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20  # GiB, largest single rank
    steps = res.constant.steps + res.fixed.steps
    print(f"big    3D N {p.n}: lammps 2 ranks {tt:.0f} s for both tests ({steps} steps, "
          f"{1e9 * tt / (steps * p.n):.0f} ns per particle-step overall), peak RSS per rank {rss:.2f} GiB "
          f"({rss * 2**30 * 2 / p.n:.0f} B per sphere over both ranks); E {res.E:.4g} Pa, nu {res.nu:.4f}; "
          f"packing tiled in {tp:.0f} s", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="N = 2k, 8k only")
    ap.add_argument("--sizes", help="comma-separated N instead")
    ap.add_argument("--dims", default="2,3", help="comma-separated dimensions of the step case")
    ap.add_argument("--no-eval", action="store_true", help="skip the evaluation wall times")
    ap.add_argument("--big", nargs="?", const=100_000, type=int, metavar="N",
                    help="instead, one 3D evaluation of N spheres on 2 ranks (default 1e5)")
    args = ap.parse_args()
    print(f"{cpu_model()}; LAMMPS wheel {lammps_wheel_version()}", flush=True)
    if args.big:
        big_case(args.big)
        return
    ns = (2000, 8000) if args.quick else (2000, 8000, 32000)
    if args.sizes:
        ns = tuple(int(v) for v in args.sizes.split(","))
    for dim in (int(v) for v in args.dims.split(",")):
        for n in ns:
            step_case(dim, n)
    if args.no_eval:
        return
    spec = PackingSpec(dim=2, n=1833, radius=RadiusSpec("mono", 0.1), seed=1,
                       material=Material(kn=1e8, ks=5e7, friction=0.1))
    eval_case("case 1 (2D, 1833 discs)", NumbaDEM().make_packing(spec))
    eval_case("3D 8k spheres", dense_packing(3, 8000))


if __name__ == "__main__":
    main()
