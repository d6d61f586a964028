"""``stiffcal study``: the paper's parameter studies as commands (here: ``packing-fit``, Fig. 10)."""

from __future__ import annotations

import csv
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from .common import Progress, add_json, emit, subparser

FIELDS = ("dim", "friction", "seed", "n", "porosity", "coordination", "parameter", "seconds")


def register(sub) -> None:
    p = sub.add_parser("study", help="parameter studies of the paper (Section 3-4)")
    ss = p.add_subparsers(dest="study", metavar="STUDY")
    q = subparser(ss, "packing-fit", "packing parameter 1/((1-phi) Nc_bar) against initial friction (Fig. 10)",
                  "stiffcal study packing-fit --dim 2 --dim 3 -o calib/data --workers 2",
                  description="Compact packings with initial friction 0..1, fit the packing parameter "
                              "1/((1-phi) Nc_bar) by a quadratic (Fig. 10). Writes packing_fit.csv (one row a "
                              "packing, written as soon as known; a rerun resumes), packing_fit.json (the fit "
                              "the calibrator's --estimate fit uses when it is calib/data/packing_fit.json) "
                              "and packing_fit.png.")
    q.add_argument("--simulator", default="numba")
    q.add_argument("--dim", type=int, action="append", choices=(2, 3), help="repeat for both (default 2 and 3)")
    q.add_argument("--frictions", default="0,0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9,1.0",
                   help="comma-separated initial friction coefficients")
    q.add_argument("--n2", type=int, default=1000, help="discs per 2D packing")
    q.add_argument("--n3", type=int, default=2000, help="spheres per 3D packing")
    q.add_argument("--radius2", type=float, default=0.1)
    q.add_argument("--radius3", type=float, default=0.25)
    q.add_argument("--seed", type=int, default=1)
    q.add_argument("--quick", action="store_true", help="small packings, 5 frictions: a couple of minutes")
    q.add_argument("--workers", type=int, default=1, help="parallel processes")
    q.add_argument("-o", "--out", default="runs/packing-fit", help="output directory")
    add_json(q)
    q.set_defaults(func=run_packing_fit)
    p.set_defaults(func=lambda a: (p.print_help(), 0)[1])


def run_packing_fit(args) -> int:
    from ..errors import UsageError
    from ..packing_fit import FitPoint, fit_quadratic, packing_point, write_fit
    from ..plots import plot_packing_fit
    from .common import parse_floats

    dims = sorted(set(args.dim or [2, 3]))
    fr = parse_floats(args.frictions, "--frictions", tuple(range(2, 101)))
    if any(not (0.0 <= f <= 10.0) for f in fr):
        raise UsageError(f"--frictions = {args.frictions!r}: every friction must be in [0, 10]")
    n2, n3 = args.n2, args.n3
    if args.quick:
        fr, n2, n3 = [0.0, 0.25, 0.5, 0.75, 1.0], 400, 600
    if args.workers < 1:
        raise UsageError(f"--workers = {args.workers} must be >= 1")
    from simulators.registry import get_simulator

    sim = get_simulator(args.simulator)
    for d in dims:
        sim.check_dim(d)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    table = out / "packing_fit.csv"
    done: list[FitPoint] = []
    if table.exists():
        with open(table, newline="") as fh:
            for row in csv.DictReader(fh):
                done.append(FitPoint(**{k: (int(row[k]) if k in ("dim", "seed", "n") else float(row[k]))
                                        for k in FIELDS}))
    else:
        with open(table, "w", newline="") as fh:
            csv.writer(fh).writerow(FIELDS)
    have = {(p.dim, p.friction, p.seed, p.n) for p in done}
    jobs = []
    for d in dims:
        n, r = (n2, args.radius2) if d == 2 else (n3, args.radius3)
        for f in fr:
            if (d, f, args.seed, n) not in have:
                jobs.append((args.simulator, d, f, n, r, args.seed))
    bar = Progress(enabled=not args.quiet)
    total = len(jobs)
    bar("packing-fit: compacting packings", 0, max(total, 1))

    def keep(pt: FitPoint, k: int) -> None:
        done.append(pt)
        with open(table, "a", newline="") as fh:
            csv.writer(fh).writerow([getattr(pt, f) for f in FIELDS])
        bar("packing-fit: compacting packings", k, max(total, 1))
        bar.postfix(dim=pt.dim, friction=pt.friction, P=f"{pt.parameter:.4f}")

    if args.workers == 1:
        for k, j in enumerate(jobs, 1):
            keep(packing_point(*j), k)
    else:
        with ProcessPoolExecutor(max_workers=args.workers) as ex:
            for k, pt in enumerate(ex.map(_point_star, jobs), 1):
                keep(pt, k)
    bar.close()
    fits = {}
    for d in dims:
        n = n2 if d == 2 else n3
        pts = sorted((p for p in done if p.dim == d and p.seed == args.seed and p.n == n and p.friction in fr),
                     key=lambda p: p.friction)
        if len(pts) >= 3:
            fits[d] = fit_quadratic(pts)
            fits[d].update(n=n, radius=args.radius2 if d == 2 else args.radius3, seed=args.seed,
                           simulator=args.simulator)
    cmd = "stiffcal study packing-fit " + " ".join(sys.argv[3:]) if sys.argv[1:3] == ["study", "packing-fit"] \
        else "stiffcal study packing-fit"
    write_fit(out / "packing_fit.json", fits, cmd)
    plot_packing_fit(done, fits, out / "packing_fit.png")
    rows = [p.__dict__ for p in sorted(done, key=lambda p: (p.dim, p.friction))]

    def text() -> str:
        lines = [f"{'dim':>3} {'friction':>8} {'porosity':>9} {'Nc_bar':>7} {'P':>8}"]
        lines += [f"{p['dim']:>3} {p['friction']:>8.3f} {p['porosity']:>9.4f} {p['coordination']:>7.3f} "
                  f"{p['parameter']:>8.4f}" for p in rows]
        for d, fit in fits.items():
            c0, c1, c2 = fit["coef"]
            lines.append(f"{d}D fit: P = {c0:.4f} + {c1:.4f} f + {c2:.4f} f^2 (rms {fit['rms']:.2g})")
        lines.append(f"written: {table}, {out / 'packing_fit.json'}, {out / 'packing_fit.png'}")
        return "\n".join(lines)

    emit(args, {"points": rows, "fits": {str(k): v for k, v in fits.items()}}, text)
    return 0


def _point_star(job):
    from ..packing_fit import packing_point

    return packing_point(*job)
