"""The numba engine's thread choice on an idle machine and with one core held by another process.

Usage::

    python benchmarks/bench_threads.py [--n 8000] [--dim 3] [--repeat 2]

For each machine state (idle; one core held by a busy-loop process started here and stopped at
the end) it runs the same ``fixed_lateral`` test of one packing with ``threads=1``, with the
full thread pool fixed (``threads=<pool>``) and with the default (the adaptive choice of
``simulators/dem/threads.py``), and prints one line a case: wall seconds (best of
``--repeat``), the ratio to one thread, and the steps each count ran. The goal (issue "runs
that cannot be corrupted", item 13): the default never more than 1.5x slower than one thread
because another process holds a core. Results are bitwise the same in every case (checked).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import time

from _machine import cpu_model  # benchmarks/ is on the path when a script runs


def _busy(stop) -> None:  # pragma: no cover - a load generator
    x = 0
    while not stop.is_set():
        for _ in range(100000):
            x += 1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=8000)
    ap.add_argument("--dim", type=int, default=3, choices=(2, 3))
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()

    import numba

    from simulators.packing import Material
    from simulators.registry import get_simulator
    from simulators.spec import PackingSpec, RadiusSpec, TestParams

    pool = numba.config.NUMBA_NUM_THREADS
    sim = get_simulator("numba")
    spec = PackingSpec(dim=a.dim, n=a.n, radius=RadiusSpec("uniform", 0.08, 0.12), stress=1e5, seed=1,
                       material=Material(kn=1e7, ks=5e6, friction=0.3))
    packing = sim.make_packing(spec)
    print(f"# {cpu_model()}, {os.cpu_count()} cores, numba pool {pool}; {a.dim}D, {packing.n} particles, "
          "fixed_lateral test (ramp, equilibrium, loading)")
    cases = {"threads=1": {"threads": 1}, f"threads={pool}": {"threads": pool}, "default": {}}
    for state in ("idle", "one core busy"):
        stop = mp.Event()
        load = None
        if state != "idle":
            load = mp.Process(target=_busy, args=(stop,), daemon=True)
            load.start()
            time.sleep(1.0)
        ref = None
        times = {}
        for name, opts in cases.items():
            best, res = float("inf"), None
            for _ in range(a.repeat):
                t0 = time.perf_counter()
                res = sim.run_test(packing, "fixed_lateral", TestParams(kn=1e7, ks=5e6, options=opts))
                best = min(best, time.perf_counter() - t0)
            times[name] = best
            if ref is None:
                ref = res.slope
            same = "bitwise" if res.slope == ref else f"DIFFERS {res.slope / ref - 1:.1e}"
            steps = res.extra.get("threads_steps", {})
            print(f"{state:14s} {name:10s} {best:8.2f} s  ratio to 1 thread {best / times['threads=1']:5.2f}  "
                  f"steps per count {steps}  switches {res.extra.get('thread_switches', 0)}  slope {same}")
        if load is not None:
            stop.set()
            load.join(timeout=5)


if __name__ == "__main__":
    main()
