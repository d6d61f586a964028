"""``stiffcal scan RUN_DIR``: every Ks/Kn branch that meets a finished calibration's target."""

from __future__ import annotations

from .common import add_json, emit, progress_for, subparser

EXAMPLE = "stiffcal scan runs/default                      # linear engine, Ks/Kn 0.01-100, 17 points"


def register(sub) -> None:
    p = subparser(sub, "scan", "is the calibrated (Kn, Ks) unique? scan nu* over Ks/Kn at E* = E", EXAMPLE,
                  description="For each Ks/Kn of a log grid, Kn is rescaled until E* meets the run's target E "
                              "(E* scales with Kn at fixed Ks/Kn), and nu* is kept; every crossing of the target nu "
                              "is solved to the run's tolerance and reported, and the result's warnings say when "
                              "there is more than one and which one the calibration returned. Writes "
                              "RUN_DIR/scan.json and scan.png (docs/uncertainty.md). stiffcal calibrate --scan "
                              "does the same after calibrating.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="a finished calibration's run directory")
    add_scan_options(p, prefix="")
    add_json(p)
    p.set_defaults(func=run)


def add_scan_options(p, prefix: str = "scan-") -> None:
    """``--[scan-]simulator``, ``--[scan-]range``, ``--[scan-]points`` (and ``--workers`` for scan itself)."""
    p.add_argument(f"--{prefix}simulator", dest="scan_simulator", metavar="NAME",
                   help=f"engine of the scan (default {DEFAULTS['simulator']}: exact and cheap; any registered one works)")
    p.add_argument(f"--{prefix}range", dest="scan_range", metavar="LO,HI",
                   help=f"Ks/Kn range of the scan (default {DEFAULTS['range']})")
    p.add_argument(f"--{prefix}points", dest="scan_points", type=int, metavar="N",
                   help=f"ratios, log-spaced (default {DEFAULTS['points']}: four per decade)")
    p.set_defaults(scan_prefix=prefix)
    if not prefix:
        p.add_argument("--workers", type=int, default=1, help="parallel processes (default 1)")


#: The scan's defaults (the options are None when not given, so a scan option without --scan is seen).
DEFAULTS = {"simulator": "linear", "range": "0.01,100", "points": 17}


def given_scan_options(args) -> list[str]:
    """The scan options given on the command line, as typed (``--scan-points`` ...)."""
    return [f"--{args.scan_prefix}{k}" for k in DEFAULTS if getattr(args, f"scan_{k}", None) is not None]


def scan_engine(args) -> str:
    """The scan's engine, checked to exist (before any work)."""
    from simulators.errors import UnknownSimulatorError
    from simulators.registry import get_simulator

    from ..errors import UsageError

    name = args.scan_simulator or DEFAULTS["simulator"]
    try:
        get_simulator(name)
    except UnknownSimulatorError as exc:
        raise UsageError(f"--{getattr(args, 'scan_prefix', '')}simulator: {exc}") from None
    return name


def ratios_from(args) -> list[float]:
    """The ratio grid of ``--range`` and ``--points``, checked."""
    import numpy as np

    from ..errors import UsageError
    from .common import parse_floats

    pre = getattr(args, "scan_prefix", "")
    text = args.scan_range or DEFAULTS["range"]
    points = DEFAULTS["points"] if args.scan_points is None else args.scan_points
    lo, hi = parse_floats(text, f"--{pre}range", (2,))
    if not (0 < lo < hi < float("inf")):
        raise UsageError(f"--{pre}range = {text!r} must be 0 < LO < HI")
    if not 3 <= points <= 200:
        raise UsageError(f"--{pre}points = {points} must be between 3 and 200")
    return [float(v) for v in np.logspace(np.log10(lo), np.log10(hi), points)]


def scan_lines(sr) -> list[str]:
    """The scan as text lines."""
    lines = [f"{'Ks/Kn':>9} {'Kn':>13} {'E*':>13} {'nu*':>8}  status"]
    for p in sr.points:
        vals = (f"{p['kn']:>13.6g} {p['E']:>13.6g} {p['nu']:>8.4f}" if "E" in p
                else f"{p.get('kn', float('nan')):>13.6g} {'':>13} {'':>8}")
        lines.append(f"{p['ratio']:>9.4g} {vals}  {p['status']}")
    for i, br in enumerate(sr.branches):
        tag = " <- the calibration's answer" if i == sr.returned else ""
        if br.get("converged"):
            aux = f", AUXETIC (lateral ratio {br['lateral_ratio']:.3g})" if br.get("auxetic") else ""
            lines.append(f"branch {i + 1}: Ks/Kn = {br['ratio']:.5g}, Kn = {br['kn']:.8g}, Ks = {br['ks']:.8g} N/m, "
                         f"E* = {br['E']:.6g}, nu* = {br['nu']:.5f}, L = {br['L']:.3g}{aux}{tag}")
        else:
            lines.append(f"branch {i + 1}: near Ks/Kn = {br['ratio']:.4g}, not solved ({br.get('error', 'no convergence')})")
    lines += [f"warning ({w['code']}): {w['message']}" for w in sr.warnings]
    return lines


def run(args) -> int:
    from ..uniqueness_run import scan_run_directory

    from ..ensemble import check_workers

    ratios, engine, workers = ratios_from(args), scan_engine(args), check_workers(args.workers)
    bar = progress_for(args)
    try:
        sr, files = scan_run_directory(args.run_dir, engine=engine, ratios=ratios, workers=workers, progress=bar)
    finally:
        bar.close()
    d = {**sr.as_dict(), "files": files}
    emit(args, d, lambda: "\n".join(scan_lines(sr) + ["written: " + ", ".join(files.values())]))
    return 0
