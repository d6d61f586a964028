"""Speed and memory of the numba DEM engine (issue 3). Prints one line of figures per case.

Cases
-----
* ``step``: ns per particle-step of the whole engine step (contacts, walls, servo, damping,
  integration, neighbour-list checks and rebuilds) on dense jammed packings, N = 2k, 8k, 32k,
  2D and 3D, 1 and 2 threads, friction 1, walls servo-held at 1 MPa.
* ``neigh``: one Verlet-list build by the numba cell list and by scipy's cKDTree.
* ``case1``: wall time of one paper case-1 evaluation (1833 discs r = 0.1 m, initial friction
  0.1, 1 MPa, Kn = 1e8, Ks = 5e7: generate, compact, both tests).
* ``memory``: peak RSS of this process and the engine's bytes per particle, with the estimate for
  a 1e6-sphere packing.

* ``--case1-table``: instead, E and nu of paper case 1 at Kn = 1e8, Ks/Kn = 0.1, 0.5, 1.0 (one
  packing compacted at Ks = 5e7, retested), in every 2D convention with nu_direct, beside the
  simplified kinematic (Eqs. 22-23, derived), static and generalised kinematic (this packing's
  contact list) predictions of :mod:`homog`.

Usage: ``nice -n 10 python benchmarks/bench_dem.py [--quick | --case1-table]`` (``--quick``:
N = 2k, 8k only).
"""

from __future__ import annotations

import argparse
import resource
import time

import numba
import numpy as np

from simulators.dem.options import resolve
from simulators.dem.simulator import NumbaDEM
from simulators.dem.state import DEMState
from simulators.dem._neighbours import build_pairs
from simulators.measure import measure_elastic
from simulators.packing import Material
from simulators.spec import PackingSpec, RadiusSpec, TestParams


def dense_packing(dim: int, n: int):
    r = 0.1 if dim == 2 else 0.25
    spec = PackingSpec(dim=dim, n=n, radius=RadiusSpec("uniform", 0.8 * r, 1.2 * r), seed=1,
                       material=Material(kn=1e8, ks=5e7, friction=0.1), stress_tolerance=0.05,
                       unbalanced_tolerance=1e-2, options={"threads": 1})
    return NumbaDEM().make_packing(spec)


def state_bytes(st: DEMState) -> int:
    return sum(a.nbytes for a in vars(st).values() if isinstance(a, np.ndarray))


def bench_step(p, threads: int, target_work: float = 2e7) -> tuple[float, DEMState]:
    st = DEMState.from_packing(p, p.material.replace(friction=1.0), resolve({"threads": threads}))
    st.wall_mode[:] = 2
    st.wall_target[:] = p.stress
    st.run(50)
    steps = max(int(target_work / p.n), 200)
    r0 = st.rebuilds
    t = time.perf_counter()
    st.run(steps)
    dt = time.perf_counter() - t
    return dt / steps / p.n * 1e9, st, st.rebuilds - r0, steps


def bench_neigh(p, method: str) -> float:
    x, r = np.ascontiguousarray(p.positions), np.ascontiguousarray(p.radii)
    skin = 0.2 * float(r.mean())
    build_pairs(x, r, skin, method)
    t = time.perf_counter()
    for _ in range(5):
        build_pairs(x, r, skin, method)
    return (time.perf_counter() - t) / 5 * 1e3


def case1_table(n: int = 1833) -> None:
    from homog import generalised, kinematic, static

    t = time.perf_counter()
    spec = PackingSpec(dim=2, n=n, radius=RadiusSpec("mono", 0.1), seed=1,
                       material=Material(kn=1e8, ks=5e7, friction=0.1))
    sim = NumbaDEM()
    p = sim.make_packing(spec)
    print(f"case1 packing ({n} discs): porosity {p.porosity:.4f}, {p.meta['steps']} steps, "
          f"{time.perf_counter() - t:.1f} s")
    for ratio in (0.1, 0.5, 1.0):
        t = time.perf_counter()
        kn, ks = 1e8, ratio * 1e8
        res = measure_elastic(sim, p, TestParams(kn=kn, ks=ks, unload=True), "paper")
        st = res.stats
        c = res.constant.contacts
        print(f"Ks/Kn {ratio}: porosity {st.porosity:.4f}, Nc {st.n_contacts}, z {st.coordination:.3f}, "
              f"Nc/S {st.contact_density:.2f} 1/m2, slopes {res.slope_constant:.5g} / {res.slope_fixed:.5g} Pa, "
              f"n {res.n:.5f}, unload ratios {res.constant.slope_unload / res.constant.slope:.4f} / "
              f"{res.fixed.slope_unload / res.fixed.slope:.4f}, {time.perf_counter() - t:.1f} s")
        for conv, row in res.all_conventions.items():
            Ek, nuk = kinematic.elastic(kn, ks, 0.1, st.contact_density, 2, conv)
            Es, nus = static.elastic(kn, ks, 0.1, st.contact_density, 2, conv)
            g = generalised.analyse(c.branch, kn, ks, st.volume, conv)
            Eg, nug = g.elastic_kinematic
            print(f"  {conv:<12} DEM E {row['E']:.4g} nu {row['nu']:.4f} nu_direct {row['nu_direct']:.4f} | "
                  f"kinematic E {float(Ek):.4g} nu {float(nuk):.4f} | generalised kin. E {Eg:.4g} nu {nug:.4f} | "
                  f"static E {float(Es):.4g} nu {float(nus):.4f}")
        if ratio == 0.5:
            rate = res.constant.extra["strain_rate"]
            half = measure_elastic(sim, p, TestParams(kn=kn, ks=ks, strain_rate=0.5 * rate), "paper")
            rows = [(c, res.all_conventions[c], half.all_conventions[c]) for c in res.all_conventions]
            print(f"  half rate ({0.5 * rate:.3g} /s, default {rate:.3g} /s, "
                  f"{res.constant.extra['loading_steps']} loading steps): " + "; ".join(
                      f"{c} dE {h['E'] / f['E'] - 1:+.2%} dnu {h['nu'] / f['nu'] - 1:+.2%} "
                      f"dnu_direct {h['nu_direct'] / f['nu_direct'] - 1:+.2%}" for c, f, h in rows))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--case1-table", action="store_true")
    ap.add_argument("--sizes", help="comma-separated N to run instead (smoke runs)")
    ap.add_argument("--no-case1", action="store_true", help="skip the case-1 evaluation")
    args = ap.parse_args()
    if args.case1_table:
        case1_table(int(args.sizes) if args.sizes else 1833)
        return
    ns = (2000, 8000) if args.quick else (2000, 8000, 32000)
    if args.sizes:
        ns = tuple(int(v) for v in args.sizes.split(","))
    print(f"numba {numba.__version__}, {numba.config.NUMBA_NUM_THREADS} threads available, "
          f"layer {numba.config.THREADING_LAYER}")
    largest = None
    for dim in (2, 3):
        for n in ns:
            t = time.perf_counter()
            p = dense_packing(dim, n)
            tp = time.perf_counter() - t
            figs = []
            for th in (1, 2):
                ns_ps, st, rb, steps = bench_step(p, th)
                figs.append(f"{th} thread{'s' if th > 1 else ''} {ns_ps:6.1f} ns")
            pairs = len(st.pi) / n
            print(f"step   dim {dim} N {n:6d}: " + ", ".join(figs) + f" per particle-step "
                  f"({steps} steps, {rb} rebuilds, {pairs:.2f} Verlet pairs/particle, porosity "
                  f"{p.porosity:.3f}, packing made in {tp:.1f} s)")
            cl, kd = bench_neigh(p, "cells"), bench_neigh(p, "kdtree")
            print(f"neigh  dim {dim} N {n:6d}: cells {cl:7.2f} ms, kdtree {kd:7.2f} ms per build")
            largest = (dim, n, st)
    dim, n, st = largest
    bpp = state_bytes(st) / n
    # 3D Verlet pairs per particle grow little with N; arrays scale linearly
    print(f"memory peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB; engine state "
          f"{bpp:.0f} B/particle at dim {dim} N {n} -> 1e6 spheres ~ {bpp * 1e6 / 2**30:.2f} GiB of state "
          "(plus the neighbour build's temporaries, about the same again)")
    if args.no_case1:
        return
    t = time.perf_counter()
    spec = PackingSpec(dim=2, n=1833, radius=RadiusSpec("mono", 0.1), seed=1,
                       material=Material(kn=1e8, ks=5e7, friction=0.1))
    sim = NumbaDEM()
    p = sim.make_packing(spec)
    tp = time.perf_counter() - t
    res = measure_elastic(sim, p, TestParams(kn=1e8, ks=5e7), "paper")
    tt = time.perf_counter() - t
    print(f"case1  1833 discs: {tt:.1f} s total (compaction {tp:.1f} s, {p.meta['steps']} steps; both tests "
          f"{tt - tp:.1f} s, {res.constant.steps + res.fixed.steps} steps); E {res.E:.4g} Pa, nu {res.nu:.4f} "
          f"(paper), porosity {p.porosity:.4f}")


if __name__ == "__main__":
    main()
