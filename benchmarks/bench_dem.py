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
* ``--neigh-large N``: instead, both Verlet builders on lattice clouds of N particles
  (default 128k; 2D triangular, 3D FCC, nearest neighbours at 2 r_mean, radii 0.9-1.1 r_mean),
  checking that they give the same list.
* ``--memory N``: instead, a real run of N spheres (default 1e6): an FCC lattice cloud as
  for ``--neigh-large`` (about half of the lattice pairs touch, so the pair arrays are at least
  those of a jammed packing), between fixed walls; the
  state is built (Verlet list included) and advanced 50 steps on 2 threads. Prints the peak RSS
  of the process (numba and LLVM included), the engine's bytes per particle and the step time.

* ``--kernels``: instead, each kernel of the step timed alone on one thread (pair kernel =
  gather + law; force sums + damping + leapfrog; walls) and the contact law alone per pair, on
  the same dense packings (default N = 2k; ``--sizes`` for others). These figures give the
  floor of the design: the law alone, per particle-step, before any gather or integration.
* ``--case1-table``: instead, E and nu of paper case 1 at Kn = 1e8, Ks/Kn = 0.1, 0.5, 1.0 (one
  packing compacted at Ks = 5e7, retested), in every 2D convention with nu_direct, beside the
  simplified kinematic (Eqs. 22-23, derived), static and generalised kinematic (this packing's
  contact list) predictions of :mod:`homog`.

Usage: ``nice -n 10 python benchmarks/bench_dem.py [--quick | --kernels | --case1-table | --memory [N]]``
(``--quick``: N = 2k, 8k only). Step times are the best of three runs of the same length (the
machine is shared; the median is printed beside it).
"""

from __future__ import annotations

import argparse
import resource
import time

import numba
import numpy as np
from numba import njit, prange

from simulators.dem.options import resolve
from simulators.dem.simulator import NumbaDEM
from simulators.dem import _kernels as K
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
    """Bytes of the state's arrays, each buffer once (``x``, ``v``, ``w`` are views of ``P``)."""
    arrays = [a for a in vars(st).values() if isinstance(a, np.ndarray)]
    owners = {id(a) for a in arrays}
    return sum(a.nbytes for a in arrays if a.base is None or id(a.base) not in owners)


def bench_step(p, threads: int, target_work: float = 1e7, reps: int = 3):
    """(best, median ns per particle-step, state, rebuilds per run, steps per run)."""
    st = DEMState.from_packing(p, p.material.replace(friction=1.0), resolve({"threads": threads}))
    st.wall_mode[:] = 2
    st.wall_target[:] = p.stress
    st.run(50)
    steps = max(int(target_work / p.n), 200)
    r0 = st.rebuilds
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        st.run(steps)
        times.append((time.perf_counter() - t) / steps / p.n * 1e9)
    return min(times), float(np.median(times)), st, (st.rebuilds - r0) / reps, steps


@njit(parallel=True, error_model="numpy")
def _law_only_2d(dt, G, g, sh, po, kn, ks, mu):
    """The 2D contact law alone (no gather), over the same chunks as the engine's pair kernel."""
    m = g.shape[1]
    nch = (m + K.CHUNK - 1) // K.CHUNK
    for c in prange(nch):
        k0 = c * K.CHUNK
        k1 = min(k0 + K.CHUNK, m)
        K._contact_2d(dt, G, c, g, sh[0], po, kn, ks, mu, k0, k1)


@njit(parallel=True, error_model="numpy")
def _law_only_3d(dt, G, g, sh, po, kn, ks, mu):
    """3D case of :func:`_law_only_2d` (a loop of its own, as in the engine: one ``prange``
    body holding both laws keeps LLVM from vectorising the 3D one)."""
    m = g.shape[1]
    nch = (m + K.CHUNK - 1) // K.CHUNK
    for c in prange(nch):
        k0 = c * K.CHUNK
        k1 = min(k0 + K.CHUNK, m)
        K._contact_3d(dt, G, c, g, sh, po, kn, ks, mu, k0, k1)


def _best_ns(f, per: int, reps: int = 5) -> float:
    """Best of ``reps`` runs of ``f`` repeated to about 3e6 items, ns per item (``per`` a call)."""
    f()
    calls = max(int(3e6 / per), 50)
    best = np.inf
    for _ in range(reps):
        t = time.perf_counter()
        for _ in range(calls):
            f()
        best = min(best, (time.perf_counter() - t) / calls / per * 1e9)
    return best


def kernels_case(p) -> str:
    """One line: each kernel of the step alone on one thread, ns per particle (law also per pair).

    The kernels run at dt = 0 on the state after 50 steps, so repeated calls see the same
    contacts (at dt = 0 nothing moves and no spring grows).
    """
    numba.set_num_threads(1)
    st = DEMState.from_packing(p, p.material.replace(friction=1.0), resolve({"threads": 1}))
    st.wall_mode[:] = 2
    st.wall_target[:] = p.stress
    st.run(50)
    numba.set_num_threads(1)
    n, m, d = st.n, len(st.pi), st.dim
    pair = _best_ns(lambda: K._pair_forces(d, 0.0, st.P, st.pi, st.pj, st.g, st.sh, st.po, st.kn,
                                           st.ks, st.mu), n)
    law_only = _law_only_2d if d == 2 else _law_only_3d
    nch = (m + K.CHUNK - 1) // K.CHUNK
    G = np.zeros((nch, K.gather_rows(d), K.CHUNK))  # every chunk's gathered inputs, for the law alone
    for c in range(nch):
        (K._gather_2d if d == 2 else K._gather_3d)(st.P, st.pi, st.pj, G, c, c * K.CHUNK,
                                                   min((c + 1) * K.CHUNK, m))
    law = _best_ns(lambda: law_only(0.0, G, st.g, st.sh, st.po, st.kn, st.ks, st.mu), m)
    big = np.full(n, np.inf)
    integ = _best_ns(lambda: K._integrate(d, 0.0, st.P, st.minv, st.iinv, st.fext, st.fw, st.po, st.istart,
                                          st.jstart, st.jidx, st.damping, st.x_ref, big, big, st.fnet,
                                          st.flags), n)
    walls = _best_ns(lambda: K._wall_forces(d, st.P, st.r, st.box, st.wcand, st.fw, st.kw, st.wforce,
                                            st.wcount), n)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return (f"kernel dim {d} N {n:6d} (1 thread, ns per particle-step): pair kernel {pair:5.1f} "
            f"(law alone {law * m / n:5.1f} = {law:4.1f} ns a pair x {m / n:.2f} pairs), force sums + "
            f"damping + leapfrog {integ:5.1f}, walls {walls:4.1f}; sum {pair + integ + walls:5.1f}")


def lattice_cloud(dim: int, n: int, r_mean: float = 0.25, seed: int = 1):
    """About ``n`` particles on a close-packed lattice (2D triangular, 3D FCC) with nearest
    neighbours at ``2 r_mean`` and radii uniform in [0.9, 1.1] r_mean: (x, r, box)."""
    if dim == 2:
        m = max(int(round(np.sqrt(n))), 1)
        i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
        x = np.stack([2 * r_mean * (i + 0.5 * (j % 2)), 2 * r_mean * np.sqrt(3) / 2 * j], -1).reshape(-1, 2)
    else:
        m = max(int(round((n / 4) ** (1 / 3))), 1)
        a = 2.0 * r_mean * np.sqrt(2.0)  # FCC cube side: nearest neighbours at 2 r_mean
        base = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
        cells = np.stack(np.meshgrid(np.arange(m), np.arange(m), np.arange(m), indexing="ij"), -1).reshape(-1, 1, 3)
        x = ((cells + base) * a).reshape(-1, 3)
    r = np.random.default_rng(seed).uniform(0.9 * r_mean, 1.1 * r_mean, len(x))
    box = np.stack([x.min(axis=0) - r_mean, x.max(axis=0) + r_mean], axis=1)
    return np.ascontiguousarray(x), r, box


def neigh_large(n: int) -> None:
    """Verlet builds by both builders on N-particle lattice clouds (2D and 3D)."""
    for dim in (2, 3):
        x, r, _ = lattice_cloud(dim, n)
        skin = 0.1 * float(r.mean())
        ref = None
        figs = []
        for method in ("cells", "kdtree"):
            pairs = build_pairs(x, r, skin, method)
            if ref is None:
                ref = pairs
            same = np.array_equal(ref[0], pairs[0]) and np.array_equal(ref[1], pairs[1])
            t = time.perf_counter()
            for _ in range(3):
                build_pairs(x, r, skin, method)
            figs.append(f"{method} {(time.perf_counter() - t) / 3 * 1e3:7.1f} ms" + ("" if same else " (DIFFERENT LIST)"))
        print(f"neigh  dim {dim} N {len(x):6d} (lattice cloud, {numba.get_num_threads()} threads): " + ", ".join(figs)
              + f" per build, {len(ref[0]) / len(x):.2f} pairs/particle")


def memory_case(n: int) -> None:
    """Peak memory of a real N-sphere state (see the module docstring)."""
    t = time.perf_counter()
    x, r, box = lattice_cloud(3, n)
    n = len(x)
    st = DEMState(x, r, box, Material(kn=1e8, ks=5e7, friction=1.0), resolve({"threads": 2}))
    built = time.perf_counter() - t
    steps = 50
    t = time.perf_counter()
    st.run(steps)
    ns_ps = (time.perf_counter() - t) / steps / n * 1e9
    st.refresh_forces()
    touching = int(np.count_nonzero(st.fnp > 0))
    print(f"memory 3D N {n}: peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.2f} GiB "
          f"(process, numba and LLVM included); engine state {state_bytes(st) / n:.0f} B/particle; "
          f"{len(st.pi) / n:.2f} Verlet pairs and {touching / n:.2f} touching pairs per particle; state "
          f"built in {built:.1f} s; {steps} steps at {ns_ps:.0f} ns per particle-step (2 threads, "
          f"{st.rebuilds} list builds)")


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
    ap.add_argument("--kernels", action="store_true",
                    help="instead, each kernel alone on one thread, and the contact law per pair")
    ap.add_argument("--sizes", help="comma-separated N to run instead (smoke runs)")
    ap.add_argument("--no-case1", action="store_true", help="skip the case-1 evaluation")
    ap.add_argument("--memory", nargs="?", const=1_000_000, type=int, metavar="N",
                    help="instead, peak memory of a real N-sphere state (default 1e6)")
    ap.add_argument("--neigh-large", nargs="?", const=128_000, type=int, metavar="N",
                    help="instead, both Verlet builders on N-particle lattice clouds (default 128k)")
    args = ap.parse_args()
    if args.memory:
        memory_case(args.memory)
        return
    if args.neigh_large:
        neigh_large(args.neigh_large)
        return
    if args.case1_table:
        case1_table(int(args.sizes) if args.sizes else 1833)
        return
    if args.kernels:
        for dim in (2, 3):
            for n in (tuple(int(v) for v in args.sizes.split(",")) if args.sizes else (2000,)):
                print(kernels_case(dense_packing(dim, n)), flush=True)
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
                best, med, st, rb, steps = bench_step(p, th)
                figs.append(f"{th} thread{'s' if th > 1 else ''} {best:6.1f} ns (median {med:.1f})")
            pairs = len(st.pi) / n
            print(f"step   dim {dim} N {n:6d}: " + ", ".join(figs) + f" per particle-step "
                  f"(3 x {steps} steps, {rb:.0f} rebuilds each, {pairs:.2f} Verlet pairs/particle, porosity "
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
