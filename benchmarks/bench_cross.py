"""Cross-validation benchmark: the numba and pymunk engines on the same saved 2D packing.

One packing of the paper's 2D case (Table 1: 1833 discs, r = 0.1 m, Kn = 1e8 N/m, initial
friction 0.1, compacted to 1 MPa) is made once by the numba engine (``--maker pymunk`` to make it
with pymunk instead) and saved; both engines then run both biaxial tests on it with the same Kn,
Ks, friction 1.0, damping 0.7 and the same explicit strain rate, for every Ks/Kn. The two engines
share no force or integration code, so agreement is a check of both. One line per Ks/Kn:

    ks/kn  E_numba nu_numba  E_pymunk nu_pymunk  dE dnu  (nu from the lateral strain too)
    ns per particle-step of each engine (wall time / (steps x N), both tests)

    nice -n 10 env NUMBA_NUM_THREADS=1 python benchmarks/bench_cross.py
    python benchmarks/bench_cross.py --n 400 --ratios 0.5          # a quick look
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from simulators.measure import measure_elastic  # noqa: E402
from simulators.io import load_packing, write_npz  # noqa: E402
from simulators.packing import Material  # noqa: E402
from simulators.registry import get_simulator  # noqa: E402
from simulators.spec import PackingSpec, RadiusSpec, TestParams  # noqa: E402


def ns_per_particle_step(e, n: int) -> float:
    """Wall time per particle-step of both tests of one ElasticResult, ns."""
    steps = e.constant.steps + e.fixed.steps
    return 1e9 * (e.constant.wall_time + e.fixed.wall_time) / (steps * n)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1833, help="number of discs (paper: 1833)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--ratios", default="0.1,0.5,1.0", help="Ks/Kn values")
    ap.add_argument("--kn", type=float, default=1e8)
    ap.add_argument("--strain-rate", type=float, default=1.5e-4,
                    help="axial strain rate of both engines, 1/s (paper's walls: 1.25e-5)")
    ap.add_argument("--maker", default="numba", help="engine that compacts the packing")
    ap.add_argument("--packing", default=None, help="reuse this saved packing instead of making one")
    ap.add_argument("--convention", default="paper")
    a = ap.parse_args()

    if a.packing and os.path.exists(a.packing):
        path = a.packing
    else:
        spec = PackingSpec(dim=2, n=a.n, radius=RadiusSpec("mono", 0.1), seed=a.seed,
                           material=Material(kn=a.kn, ks=0.5 * a.kn, friction=0.1), stress=1e6)
        t = time.perf_counter()
        made = get_simulator(a.maker).make_packing(spec)
        path = a.packing or os.path.join(tempfile.mkdtemp(prefix="bench_cross_"), "packing.npz")
        write_npz(made, path)
        print(f"# packing: {made.n} discs by {a.maker} in {time.perf_counter() - t:.1f} s, porosity "
              f"{made.porosity:.4f}, box {made.lengths[0]:.3f} x {made.lengths[1]:.3f} m, saved {path}",
              flush=True)
    packing = load_packing(path)
    threads = os.environ.get("NUMBA_NUM_THREADS", "default")
    print(f"# N = {packing.n}, Kn = {a.kn:g}, strain rate {a.strain_rate:g} 1/s, convention {a.convention}, "
          f"numba threads {threads}; dX = X_pymunk / X_numba - 1", flush=True)
    for ratio in (float(r) for r in a.ratios.split(",")):
        params = TestParams(kn=a.kn, ks=ratio * a.kn, friction=1.0, damping=0.7, strain_rate=a.strain_rate)
        res = {}
        for name in ("numba", "pymunk"):
            res[name] = measure_elastic(get_simulator(name), load_packing(path), params, a.convention)
        nb, pm = res["numba"], res["pymunk"]
        print(f"ks/kn {ratio:4.2f}  numba E {nb.E:.5e} nu {nb.nu:.4f} nu_lat {nb.nu_direct:.4f}  "
              f"pymunk E {pm.E:.5e} nu {pm.nu:.4f} nu_lat {pm.nu_direct:.4f}  "
              f"dE {pm.E / nb.E - 1:+.2%} dnu {pm.nu / nb.nu - 1:+.2%} dnu_lat {pm.nu_direct / nb.nu_direct - 1:+.2%}  "
              f"ns/particle-step numba {ns_per_particle_step(nb, packing.n):.1f} "
              f"pymunk {ns_per_particle_step(pm, packing.n):.0f}  "
              f"steps {nb.constant.steps + nb.fixed.steps} / {pm.constant.steps + pm.fixed.steps}", flush=True)


if __name__ == "__main__":
    main()
