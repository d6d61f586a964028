"""Calibration benchmark: the paper's four cases (Section 4.4) with both methods, side by side.

For each case one packing is compacted (our own, at the paper's size and settings) and both
methods calibrate on it, same targets, same first guess (the paper's row 0), same simulator.
Prints one line of figures per (case, method); with --tables also every evaluation, in the
form of Tables 3-6 (iteration, Kn, Ks, E*, nu*, errors).

    python benchmarks/bench_calibrate.py                      # all four cases, numba, retest
    python benchmarks/bench_calibrate.py --cases paper-1 --simulator linear --tables
    python benchmarks/bench_calibrate.py --mode recompact --cases paper-1
    python benchmarks/bench_calibrate.py --noise              # evaluation noise, both modes
    python benchmarks/bench_calibrate.py --cases default,paper-1,paper-2,paper-3,paper-4 \
        --methods scaled --surrogates none,auto               # two-stage against the scaled method alone

With ``--surrogates none,auto`` each (case, method) runs once directly on the simulator and once
two-stage (``calib/twostage.py``: the linear engine searches, the simulator judges), on the same
packing; the line gives the simulator's evaluations (``nfev``), the surrogate's (``sur_nfev``)
and the wall time of the calibration (``calib_s``, compaction excluded).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from calib.calibrate import run_calibration  # noqa: E402
from calib.guess import contact_density_from_parameter, first_guess  # noqa: E402
from calib.problem import make_spec, make_target  # noqa: E402
from calib.rundir import RunDirectory  # noqa: E402
from calib.settings import PAPER_PACKING_PARAMETER, from_preset  # noqa: E402
from simulators.io import write_npz  # noqa: E402
from simulators.measure import measure_elastic  # noqa: E402
from simulators.registry import get_simulator  # noqa: E402
from simulators.spec import TestParams  # noqa: E402


def guess_of(s):
    r = s.radius if s.rmax is None else 0.5 * (s.radius + s.rmax)
    P = s.packing_parameter or PAPER_PACKING_PARAMETER[s.dim]  # the default case guesses from its packing
    return first_guess(make_target(s), r, contact_density_from_parameter(P, r, s.dim),
                       convention=s.guess_convention, nu_for_guess=s.nu_for_guess)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default="paper-1,paper-2,paper-3,paper-4")
    ap.add_argument("--simulator", default="numba")
    ap.add_argument("--mode", default="retest", choices=("retest", "recompact"))
    ap.add_argument("--methods", default="paper,scaled")
    ap.add_argument("--surrogates", default="none",
                    help="comma list of surrogate settings to compare (none, auto, or an engine name)")
    ap.add_argument("--max-evals", type=int, default=12)
    ap.add_argument("--tables", action="store_true", help="print every evaluation")
    ap.add_argument("--noise", action="store_true", help="measure evaluation noise instead")
    ap.add_argument("--confirm", metavar="SIM", help="re-evaluate the final Kn, Ks once with this simulator")
    a = ap.parse_args()
    sim = get_simulator(a.simulator)
    tmp = tempfile.mkdtemp(prefix="stiffcal-bench-")
    for case in a.cases.split(","):
        s = from_preset(case, simulator=a.simulator, mode=a.mode, max_evals=a.max_evals)
        g = guess_of(s)
        t0 = time.perf_counter()
        packing = get_simulator("numba" if not sim.can_pack else a.simulator).make_packing(
            make_spec(s, g["kn"], g["ks"]))
        t_pack = time.perf_counter() - t0
        f = os.path.join(tmp, f"{case}.npz")
        write_npz(packing, f)
        if a.noise:
            noise(case, s, sim, packing, g, t_pack)
            continue
        for method in a.methods.split(","):
            for sur in a.surrogates.split(","):
                rs = s.replace(method=method, packing=f if a.mode == "retest" else None, surrogate=sur)
                t0 = time.perf_counter()
                res, _ = run_calibration(rs, sim, RunDirectory(os.path.join(tmp, f"{case}-{method}-{sur}")))
                dt = time.perf_counter() - t0
                h = res.history[-1] if res.success else min(res.history, key=lambda e: e.error)
                print(f"case={case} dim={s.dim} n={s.n} simulator={a.simulator} mode={a.mode} method={method} "
                      f"surrogate={sur} nfev={res.nfev} sur_nfev={res.surrogate.get('evaluations', 0)} "
                      f"fallback={'yes' if res.surrogate.get('fallback') else 'no'} success={res.success} "
                      f"L={res.fun:.3e} Kn={res.x['kn']:.6g} Ks={res.x['ks']:.6g} E={h.E:.6g} nu={h.nu:.4f} "
                      f"pack_s={t_pack:.1f} calib_s={dt:.1f}", flush=True)
                if a.confirm:
                    from calib.problem import make_target as _mt

                    c = measure_elastic(get_simulator(a.confirm), packing,
                                        TestParams(kn=res.x["kn"], ks=res.x["ks"], stress=s.stress), _mt(s).convention)
                    eE, enu, L = _mt(s).errors(c.E, c.nu)
                    print(f"  confirm simulator={a.confirm} E={c.E:.6g} nu={c.nu:.4f} E_err={eE:+.4f} "
                          f"nu_err={enu:+.4f} L={L:.3e}", flush=True)
                if a.tables:
                    for e in res.history:
                        print(f"  {e.index:>2} Kn={e.kn:>12.0f} Ks={e.ks:>12.0f} E={e.E:>12.0f} nu={e.nu:.3f} "
                              f"E_err={e.E_error:+.3f} nu_err={e.nu_error:+.3f} L={e.error:.2e}", flush=True)


def noise(case, s, sim, packing, g, t_pack) -> None:
    """Change Kn, Ks by one part in a million; report the change of E*, nu* in both modes."""
    conv = make_target(s).convention
    base = TestParams(kn=g["kn"], ks=g["ks"], stress=s.stress)
    pert = base.replace(kn=g["kn"] * (1 + 1e-6), ks=g["ks"] * (1 + 1e-6))
    a = measure_elastic(sim, packing, base, conv)
    b = measure_elastic(sim, packing, pert, conv)
    print(f"case={case} mode=retest dE_rel={abs(b.E / a.E - 1):.2e} dnu_rel={abs(b.nu / a.nu - 1):.2e} "
          f"dnu_direct_rel={abs(b.nu_direct / a.nu_direct - 1):.2e}", flush=True)
    if sim.can_pack:
        spec = make_spec(s, g["kn"], g["ks"])
        pa = sim.make_packing(spec)
        pb = sim.make_packing(make_spec(s, pert.kn, pert.ks))
        a = measure_elastic(sim, pa, base, conv)
        b = measure_elastic(sim, pb, pert, conv)
        print(f"case={case} mode=recompact dE_rel={abs(b.E / a.E - 1):.2e} dnu_rel={abs(b.nu / a.nu - 1):.2e} "
              f"dnu_direct_rel={abs(b.nu_direct / a.nu_direct - 1):.2e} porosity_a={pa.porosity:.5f} "
              f"porosity_b={pb.porosity:.5f}", flush=True)


if __name__ == "__main__":
    main()
