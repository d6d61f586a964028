"""Time and memory of the linear engine per packing (both tests: constant stress, fixed lateral).

Packings are generated quickly: a polydisperse hexagonal (2D) or FCC (3D) lattice squeezed
between walls, with radii spread so that only part of the lattice contacts overlap
(coordination about 5 in 2D and 8 in 3D, above that of random frictional packings, so the
timings are on the safe side). With ``--dem`` the paper-sized packings (1833 discs, 4369
spheres) are also compacted by the numba engine and timed (compaction not included);
``--packing`` times saved packings (e.g. a ``stiffcal pack --dim 3 --n 100000`` one).

Every case runs in a fresh subprocess, so its peak memory (``ru_maxrss``: the whole process,
Python and libraries included, packing generation included) is its own. One line per case: N,
unknowns, solver, CG iterations of each test, AMG setup seconds, solve seconds of both tests
(side by side: the longer of the two, which ran at the same time), the rest (network, stability filter, assembly, post-processing), the whole call, the peak
memory, E and nu; the first line names the CPU (``/proc/cpuinfo`` model name) and the load::

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_linear.py          # 2k..1e6, 2D and 3D, auto
    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_linear.py --sizes 2000 8000 32000 \\
        --solvers splu cg amg                                           # solver comparison
    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_linear.py --dem --sizes   # paper-sized numba packings
    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_linear.py --sizes --packing /tmp/p100k.npz
    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_linear.py --sizes --calibrate /tmp/p100k.npz
    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_linear.py --dims 3 --sizes 1000000 \
        --parallel false true                           # tests one after the other, then side by side

``peak`` is this process's ``ru_maxrss``; with the tests side by side (``side_by_side=yes``,
option ``parallel``) ``worker_peak`` is the forked worker's, which shares most of its pages with
this process, so ``machine_used`` (the drop of the machine's ``MemAvailable`` during the call,
sampled every 0.2 s) is the memory the run takes.

``--calibrate P`` times the whole job of issue 17's goal 4 in a fresh process, ``stiffcal
calibrate --simulator linear --packing P --E 1e8 --nu 0.2 -o DIR --no-progress --json`` (``--E``,
``--nu`` to change the target; a new temporary DIR each time): wall time, CPU time, evaluations,
whether it converged, the child's peak memory, and the re-equilibrations' Newton steps.

Run with ``OPENBLAS_NUM_THREADS=1`` on a shared machine (threaded BLAS slows CG down there) and
under ``nice``. Direct solvers are skipped on large 3D systems (``--max-direct-3d``: SuperLU's
fill-in takes minutes from 8k spheres) and Jacobi-CG above ``--max-cg`` particles (its
iterations grow like N^(1/3); minutes at 1e6).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

from _machine import cpu_model  # benchmarks/ is on the path when a script runs

KN, KS = 1e8, 5e7

#: Default sizes: 2k to 1e6.
SIZES = [2000, 8000, 32000, 100000, 320000, 1000000]


def lattice_packing(dim: int, n: int, seed: int = 1, r: float = 1e-3):
    """About ``n`` particles on a squeezed, polydisperse hex / FCC lattice between walls.

    Parameters
    ----------
    dim : {2, 3}
    n : int
        Target number of particles (2D: the nearest square ``m^2``; 3D: ``4 m^3``).
    seed : int
    r : float
        Mean radius, m.
    """
    from simulators.packing import Material, Packing

    rng = np.random.default_rng(seed)
    squeeze, spread = 2e-3, (4e-3 if dim == 2 else 6e-3)
    a = 2 * r * (1 - squeeze)
    if dim == 2:
        m = int(round(np.sqrt(n)))
        i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
        x = np.stack([(i + 0.5 * (j % 2)) * a, j * a * np.sqrt(3) / 2], axis=-1).reshape(-1, 2)
    else:
        c = a * np.sqrt(2)
        m = max(1, int(round((n / 4) ** (1 / 3))))
        basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
        g = np.stack(np.meshgrid(*[np.arange(m)] * 3, indexing="ij"), axis=-1).reshape(-1, 1, 3)
        x = ((g + basis[None]) * c).reshape(-1, 3)
    x = x.astype(float)
    x += rng.normal(0, 0.05 * squeeze * r, x.shape)
    rad = r * (1 + spread * rng.uniform(-1, 1, len(x)))
    gap = r * (1 - 2 * squeeze)
    box = np.stack([x.min(0) - gap, x.max(0) + gap], axis=1)
    return Packing(x, rad, box, Material(kn=KN, ks=KS), stress=1e6, meta={"source": "lattice"})


def dem_packing(dim: int, n: int):
    from simulators.dem.simulator import NumbaDEM
    from simulators.packing import Material
    from simulators.spec import PackingSpec, RadiusSpec

    spec = PackingSpec(dim=dim, n=n, radius=RadiusSpec("uniform", 0.08, 0.12), seed=1,  # paper-like
                       material=Material(kn=KN, ks=KS, friction=0.1))
    return NumbaDEM().make_packing(spec)


def _warm_up(dim: int) -> None:
    """Imports, pyamg, and the compiled contact kernel, on a tiny lattice (not timed)."""
    from simulators.linear import blocks
    from simulators.linear.network import network_from_packing
    from simulators.linear.stability import held_subset

    net = network_from_packing(lattice_packing(dim, 200))
    h = held_subset(net, KN, KS, KN)
    blocks.contact_blocks(blocks.chunk_network(net, np.flatnonzero(h.contacts)), KN, KS, h.rot_basis,
                          True, compiled=True)


class MemorySampler:
    """The machine's memory in use above what it was at the start (drop of ``MemAvailable``,
    sampled every 0.2 s by a thread): with the tests side by side the forked worker shares most
    of its pages with this process, so neither process's ``ru_maxrss`` alone nor their sum is
    what the run takes; this is (other jobs' memory changes included)."""

    def __init__(self):
        import threading

        from simulators.resources import available_memory

        self._avail = available_memory
        self.start = available_memory() or 0.0
        self.low = self.start
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self):
        while not self._stop.wait(0.2):
            self.low = min(self.low, self._avail() or self.low)

    def stop(self) -> float:
        """GiB used at the peak."""
        self._stop.set()
        self._t.join()
        return (self.start - self.low) / 2**30


def one(kind: str, dim: int, n: int, solver: str, path: str | None, parallel="auto") -> dict:
    """Both tests of one packing in this process; the figures as a dict."""
    from simulators.io import load_packing
    from simulators.linear.simulator import LinearResponse
    from simulators.measure import measure_elastic
    from simulators.spec import TestParams

    if kind == "file":
        p = load_packing(path)
    elif kind == "numba":
        p = dem_packing(dim, n)
    else:
        p = lattice_packing(dim, n)
    _warm_up(p.dim)
    sim = LinearResponse()
    params = TestParams(kn=float(p.material.kn), ks=float(p.material.ks),
                        options={"solver": solver, "parallel": parallel})
    mem = MemorySampler()
    t0 = time.perf_counter()
    r = measure_elastic(sim, p, params, "intrinsic" if p.dim == 2 else "3d")
    dt = time.perf_counter() - t0
    used = mem.stop()
    c, f = r.constant.extra, r.fixed.extra
    setup = c["setup_seconds"] + f["setup_seconds"]
    # side by side the two solves overlap: their wall time is the longer one
    both = (c["solve_seconds"], f["solve_seconds"])
    solve = max(both) if c.get("side_by_side") else sum(both)
    return {"label": kind, "dim": p.dim, "N": p.n, "contacts": c["contacts_used"], "unknowns": c["unknowns"],
            "removed": c["removed_particles"], "solver": solver, "method": c["solver"],
            "it_constant": c["iterations"], "it_fixed": f["iterations"], "setup": setup, "solve": solve,
            "rest": dt - setup - solve, "total": dt,
            "peak_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20,
            "worker_gb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20,
            "used_gb": used, "side_by_side": bool(c.get("side_by_side")),
            "E": r.E, "nu": r.nu, "slope_constant": r.slope_constant, "slope_fixed": r.slope_fixed}


def line(d: dict) -> str:
    solver = d["solver"] + ("=" + d["method"] if d["solver"] == "auto" else "")
    return (f"{d['label']:7s} dim={d['dim']} N={d['N']:8d} contacts={d['contacts']:8d} unknowns={d['unknowns']:8d} "
            f"solver={solver:9s} iterations={d['it_constant']:4d}+{d['it_fixed']:<4d} setup={d['setup']:7.2f}s "
            f"solve={d['solve']:7.2f}s rest={d['rest']:7.2f}s total={d['total']:7.2f}s "
            f"peak={d['peak_gb']:5.2f}GiB side_by_side={'yes' if d['side_by_side'] else 'no'} "
            f"worker_peak={d['worker_gb']:5.2f}GiB machine_used={d['used_gb']:5.2f}GiB "
            f"E={d['E']:.6g} nu={d['nu']:.5f}")


def run(kind: str, dim: int, n: int, solver: str, path: str | None = None, parallel="auto") -> None:
    """One case in a fresh subprocess; print its line (or why it failed)."""
    cmd = [sys.executable, __file__, "--one", json.dumps([kind, dim, n, solver, path, parallel])]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        msg = (p.stderr.strip().splitlines() or ["?"])[-1]
        print(f"{kind:7s} dim={dim} N={n:8d} solver={solver:9s} failed: {msg}", flush=True)
        return
    print(line(json.loads(p.stdout.strip().splitlines()[-1])), flush=True)


def calibrate(path: str, E: float, nu: float) -> None:
    """``stiffcal calibrate --simulator linear`` on the packing ``path`` in a fresh process; one line."""
    import shutil
    import tempfile

    out = tempfile.mkdtemp(prefix="bench_linear_cal_")
    try:
        cmd = [sys.executable, "-m", "calib.cli.main", "-v", "calibrate", "--simulator", "linear", "--packing", path,
               "--E", repr(E), "--nu", repr(nu), "-o", os.path.join(out, "run"), "--no-progress", "--json"]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
        if p.returncode != 0:
            msg = (p.stderr.strip().splitlines() or ["?"])[-1]
            print(f"calibrate {path}: failed ({p.returncode}) after {wall:.1f} s: {msg}", flush=True)
            return
        d = json.loads(p.stdout)
        hist = d.get("history", [])
        newton = [line for line in p.stderr.splitlines() if "Newton steps" in line]
        print(f"calibrate packing={os.path.basename(path)} E={E:g} nu={nu:g}: wall={wall:7.1f}s cpu={cpu:7.1f}s "
              f"evaluations={d.get('nfev', len(hist))} success={d.get('success')} "
              f"L={min((h['error'] for h in hist), default=float('nan')):.3g} "
              f"peak={after.ru_maxrss / 2**20:5.2f}GiB (largest child so far) "
              f"kn={d.get('x', {}).get('kn', float('nan')):.6g} ks={d.get('x', {}).get('ks', float('nan')):.6g} "
              f"warnings={len(d.get('warnings', []))}", flush=True)
        for h in hist:
            print(f"#   evaluation: Kn={h['kn']:.6g} Ks={h['ks']:.6g} E={h['E']:.6g} nu={h['nu']:.5f} "
                  f"L={h['error']:.3g} {h['seconds']:.1f}s", flush=True)
        for line in newton:
            print(f"#   {line.strip()}", flush=True)
    finally:
        shutil.rmtree(out, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=SIZES)
    ap.add_argument("--dims", type=int, nargs="+", default=[2, 3])
    ap.add_argument("--solvers", nargs="+", default=["auto"])
    ap.add_argument("--dem", action="store_true", help="also time numba-compacted paper-sized packings")
    ap.add_argument("--packing", nargs="*", default=[], help="also time these saved packings")
    ap.add_argument("--max-direct-3d", type=int, default=5000,
                    help="skip LU solvers on 3D packings larger than this (their fill-in explodes)")
    ap.add_argument("--max-direct-2d", type=int, default=400000,
                    help="skip LU solvers on 2D packings larger than this")
    ap.add_argument("--max-cg", type=int, default=100000, help="skip Jacobi-CG above this many particles")
    ap.add_argument("--calibrate", nargs="*", default=[], metavar="PACKING",
                    help="also time 'stiffcal calibrate --simulator linear' on these packings (issue 17, goal 4)")
    ap.add_argument("--E", type=float, default=1e8, help="target E of --calibrate, Pa")
    ap.add_argument("--nu", type=float, default=0.2, help="target nu of --calibrate")
    ap.add_argument("--parallel", nargs="+", default=["auto"], choices=["auto", "true", "false"],
                    help="the linear engine's option parallel (tests side by side); several: each in turn")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(one(*json.loads(args.one))))
        return
    print(f"# {cpu_model()}, {os.cpu_count()} cores; load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}; "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}", flush=True)
    for f in args.calibrate:
        calibrate(f, args.E, args.nu)
    par = [{"auto": "auto", "true": True, "false": False}[v] for v in args.parallel]
    for f in args.packing:
        for s in args.solvers:
            for q in par:
                run("file", 0, 0, s, f, q)
    for dim in args.dims:
        for n in args.sizes:
            for s in args.solvers:
                big = n > (args.max_direct_3d if dim == 3 else args.max_direct_2d)
                if (s in ("splu", "spsolve", "splu-colamd") and big) or (s == "cg" and n > args.max_cg):
                    print(f"lattice dim={dim} N={n:8d} solver={s:9s} skipped (--max-direct-{dim}d / --max-cg)",
                          flush=True)
                    continue
                for q in par:
                    run("lattice", dim, n, s, parallel=q)
        if args.dem:
            for s in args.solvers:
                for q in par:
                    run("numba", dim, 1833 if dim == 2 else 4369, s, parallel=q)


if __name__ == "__main__":
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
    main()
