"""Packings against N, and both dynamic tests of the largest, on the numba engine (issue 17, goals 3-4).

Prints one line per case, with the CPU named.

Cases
-----
* ``pack``: ``stiffcal pack --dim 3 --n N [--option compaction=affine]`` as the command line makes it (monodisperse spheres
  r = 0.1 m, initial friction 0.1, Kn = 1e8, Ks = 5e7, 1 MPa, seed 1, the default equilibrium
  criteria: every wall stress within 1%, unbalanced-force ratio below 1e-3) for each N: wall
  time, of which the random sequential addition, steps, Verlet-list builds and wall-candidate
  refreshes, the final base skin, porosity, and the peak resident memory of the process that
  made it (one fresh process per N, numba and LLVM included). Then the growth exponent of the
  time between the two largest N and the time it predicts for 1e6 spheres.
* ``--test``: both dynamic tests (``constant_stress`` and ``fixed_lateral``, from one
  re-equilibration, the engine's defaults, Kn = 1e8, Ks = 5e7) of the two largest packings: wall
  time, steps, list builds and the peak resident memory of that process; then the growth
  exponents of time and memory between them and what they predict for 1e6 spheres.

Usage: ``nice -n 5 python benchmarks/bench_pack.py [--sizes 10000,30000,100000] [--compaction
affine] [--test] [--threads 2] [--keep DIR] [--log FILE]`` (``--keep``: write each packing as
``DIR/pack_COMPACTION_N.npz``; the test reuses the largest one from there if it exists;
``--log``: every progress report as a JSON line, to follow a long run). The machine is shared: absolute times are noisy.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time

from _machine import cpu_model  # benchmarks/ is on the path when a script runs

HERE = os.path.dirname(os.path.abspath(__file__))


def _peak_gib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20


def _spec(n: int, threads: int | None, compaction: str = "walls"):
    from simulators.packing import Material
    from simulators.spec import PackingSpec

    opts = {"compaction": compaction}
    if threads is not None:
        opts["threads"] = threads
    return PackingSpec(dim=3, n=n, material=Material(kn=1e8, ks=5e7, friction=0.1), stress=1e6, seed=1,
                       options=opts)


def _states():
    """Record every DEMState made in this process (for its list counters)."""
    from simulators.dem import state as S

    made = []
    init = S.DEMState.__init__

    def rec(self, *a, **k):
        init(self, *a, **k)
        made.append(self)

    S.DEMState.__init__ = rec
    return made


def one_pack(n: int, threads: int | None, keep: str | None, compaction: str,
             log_path: str | None = None) -> dict:
    from simulators import generate
    from simulators.dem.simulator import NumbaDEM
    from simulators.io import write_npz

    made = _states()
    spec = _spec(n, threads, compaction)
    t = time.perf_counter()
    generate.random_assembly(spec)
    t_rsa = time.perf_counter() - t
    stages: dict[str, list[float]] = {}  # stage -> [first report s, last report s, steps at last]
    log = open(log_path, "a") if log_path else None

    def progress(stage, done, total, info=None):
        now = time.perf_counter() - t
        steps = made[-1].steps if made else 0
        stages.setdefault(stage, [now, now, steps])[1:] = [now, steps]
        if log:
            log.write(json.dumps({"n": n, "t": round(now, 2), "stage": stage, "steps": steps,
                                  "builds": made[-1].rebuilds if made else 0,
                                  "threads": made[-1].threads if made else 0, **(info or {})}) + "\n")
            log.flush()

    t = time.perf_counter()
    p = NumbaDEM().make_packing(spec, progress=progress)
    total = time.perf_counter() - t
    st = made[-1]
    if keep:
        os.makedirs(keep, exist_ok=True)
        write_npz(p, os.path.join(keep, f"pack_{compaction}_{n}.npz"))
    return {"n": n, "seconds": total, "rsa": t_rsa, "steps": int(p.meta["steps"]), "builds": st.rebuilds,
            "refreshes": st.wall_refreshes, "skin": st.skin / st.skin0, "porosity": float(p.porosity),
            "threads": st.threads, "peak_gib": _peak_gib(),
            "stages": {k: [round(v[1], 1), int(v[2])] for k, v in stages.items()}}


def one_test(n: int, threads: int | None, keep: str | None, compaction: str) -> dict:
    from simulators.dem.simulator import NumbaDEM
    from simulators.io.npz import read_npz
    from simulators.measure import measure_elastic
    from simulators.spec import TestParams

    path = os.path.join(keep, f"pack_{compaction}_{n}.npz") if keep else None
    if path and os.path.exists(path):
        p = read_npz(path)
    else:
        p = NumbaDEM().make_packing(_spec(n, threads, compaction))
    made = _states()
    opts = {} if threads is None else {"threads": threads}
    t = time.perf_counter()
    res = measure_elastic(NumbaDEM(), p, TestParams(kn=1e8, ks=5e7, options=opts), "3d")
    total = time.perf_counter() - t
    return {"n": n, "seconds": total, "steps": int(res.constant.steps + res.fixed.steps),
            "builds": sum(s.rebuilds for s in made), "E": float(res.E), "nu": float(res.nu),
            "peak_gib": _peak_gib()}


def _child(kind: str, n: int, threads: int | None, keep: str | None, compaction: str,
           log_path: str | None = None) -> dict:
    cmd = [sys.executable, os.path.abspath(__file__), "--child", kind, "--sizes", str(n), "--compaction", compaction]
    if log_path:
        cmd += ["--log", log_path]
    if threads is not None:
        cmd += ["--threads", str(threads)]
    if keep:
        cmd += ["--keep", keep]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=os.path.dirname(HERE)).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="10000,30000,100000", help="comma-separated N")
    ap.add_argument("--test", action="store_true", help="also both dynamic tests of the largest packing")
    ap.add_argument("--threads", type=int, help="numba threads (default: the engine's choice)")
    ap.add_argument("--keep", help="directory for the packings (pack_COMPACTION_N.npz)")
    ap.add_argument("--compaction", default="walls", choices=("walls", "affine"),
                    help="the engine's compaction option (default walls, as stiffcal pack)")
    ap.add_argument("--log", help="append every progress report of the compactions to this file "
                    "(JSON lines: seconds, stage, steps, list builds, threads, stress error, unbalanced)")
    ap.add_argument("--child", choices=("pack", "test"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    ns = [int(v) for v in args.sizes.split(",")]
    if args.child:
        if args.child == "pack":
            print(json.dumps(one_pack(ns[0], args.threads, args.keep, args.compaction, args.log)))
        else:
            print(json.dumps(one_test(ns[0], args.threads, args.keep, args.compaction)))
        return
    print(f"{cpu_model()}; {os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f} at start", flush=True)
    rows = []
    for n in ns:
        r = _child("pack", n, args.threads, args.keep, args.compaction, args.log)
        rows.append(r)
        split = "; ".join(f"{k}: {v[1]} steps by {v[0]:.0f} s" for k, v in r["stages"].items())
        print(f"pack   3D N {n:7d} ({args.compaction}): {r['seconds']:7.1f} s (random addition {r['rsa']:.1f} s), {r['steps']} steps, "
              f"{r['builds']} list builds, {r['refreshes']} wall-candidate refreshes, final base skin "
              f"{r['skin']:.2f} x the option, porosity {r['porosity']:.4f}, {r['threads']} threads at the end, "
              f"peak RSS {r['peak_gib']:.2f} GiB (stages, cumulative: {split})", flush=True)
    if len(rows) >= 2:
        a, b = rows[-2], rows[-1]
        k = math.log(b["seconds"] / a["seconds"]) / math.log(b["n"] / a["n"])
        ks = math.log(b["steps"] / a["steps"]) / math.log(b["n"] / a["n"])
        est = b["seconds"] * (1e6 / b["n"]) ** k
        print(f"growth between N = {a['n']} and {b['n']}: time ~ N^{k:.2f} (steps ~ N^{ks:.2f}); 1e6 spheres "
              f"predicted {est:.0f} s ({est / 60:.0f} min)", flush=True)
    if args.test:
        tests = []
        for n in ns[-2:]:
            r = _child("test", n, args.threads, args.keep, args.compaction)
            tests.append(r)
            print(f"test   3D N {n:7d}: both dynamic tests {r['seconds']:.1f} s ({r['steps']} steps, {r['builds']} list "
                  f"builds), peak RSS {r['peak_gib']:.2f} GiB; E {r['E']:.4g} Pa, nu {r['nu']:.4f}", flush=True)
        if len(tests) == 2:
            a, b = tests
            k = math.log(b["seconds"] / a["seconds"]) / math.log(b["n"] / a["n"])
            km = math.log(b["peak_gib"] / a["peak_gib"]) / math.log(b["n"] / a["n"])
            print(f"growth of both tests between N = {a['n']} and {b['n']}: time ~ N^{k:.2f}, peak RSS ~ N^{km:.2f}; "
                  f"1e6 spheres predicted {b['seconds'] * (1e6 / b['n']) ** k / 60:.0f} min, "
                  f"{b['peak_gib'] * (1e6 / b['n']) ** km:.1f} GiB", flush=True)


if __name__ == "__main__":
    main()
