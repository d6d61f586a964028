"""``stiffcal export``: write a calibrated contact model the way LAMMPS, LIGGGHTS, YADE or PFC reads it.

From a finished run directory (``result.json`` + ``config.json``, see :mod:`calib.export`) or
from stiffnesses given directly (``--kn --ks``). Without ``-o`` the text goes to stdout.
"""

from __future__ import annotations

from datetime import datetime, timezone

from .common import add_json, emit, subparser

EXAMPLE = """stiffcal export runs/mine --to lammps -o contact.lmp
  stiffcal export runs/mine --to yade                    # print the YADE lines
  stiffcal export --kn 1.09e7 --ks 3.5e6 --dim 2 --radius 0.1 --to pfc"""


def register(sub) -> None:
    """Add ``export`` to the ``stiffcal`` subparsers."""
    from ..export import WRITERS

    p = subparser(sub, "export", "write the calibrated Kn, Ks for LAMMPS, LIGGGHTS, YADE, PFC or as JSON", EXAMPLE,
                  description="Write the contact model of a converged calibration run (or of --kn, --ks) in "
                              "the target code's syntax, with comments giving E, nu, the convention, the packing "
                              "and the date. 2D stiffnesses are per unit thickness; the text says how a code "
                              "with another disc thickness scales them.")
    p.add_argument("run_dir", nargs="?", metavar="RUN_DIR", help="run directory of 'stiffcal calibrate'")
    p.add_argument("--to", required=True, choices=sorted(WRITERS), help="target code")
    p.add_argument("-o", "--output", metavar="FILE", help="write here (default: print)")
    g = p.add_argument_group("without a run directory")
    g.add_argument("--kn", type=float, help="normal contact stiffness, N/m")
    g.add_argument("--ks", type=float, help="tangential contact stiffness, N/m")
    g.add_argument("--friction", type=float, help="friction coefficient (default 1.0)")
    g.add_argument("--damping", type=float, help="local damping coefficient (default 0.7)")
    g.add_argument("--wall-kn", type=float, help="wall normal stiffness, N/m (default: --kn)")
    g.add_argument("--dim", type=int, choices=(2, 3), help="2 (discs, per unit thickness) or 3 (default 3)")
    g.add_argument("--radius", type=float, help="median particle radius, m (YADE's young, PFC's emod)")
    g.add_argument("--E", type=float, help="the E the stiffnesses give, Pa (for the comments)")
    g.add_argument("--nu", type=float, help="the nu they give (for the comments)")
    g.add_argument("--convention", choices=("paper", "intrinsic", "plane-strain"), help="2D convention of E, nu")
    add_json(p)
    p.set_defaults(func=run)


_DIRECT = ("kn", "ks", "friction", "damping", "wall_kn", "dim", "radius", "E", "nu", "convention")


def _model(args):
    from ..errors import UsageError
    from ..export import ContactModel
    from ..export_run import model_from_run

    given = [k for k in _DIRECT if getattr(args, k) is not None]
    if args.run_dir:
        if given:
            raise UsageError(f"--{given[0].replace('_', '-')} is for stiffnesses given directly; a run directory "
                             "holds its own model (drop it or RUN_DIR)")
        return model_from_run(args.run_dir)
    if args.kn is None or args.ks is None:
        raise UsageError("give a RUN_DIR of 'stiffcal calibrate', or --kn and --ks")
    dim = 3 if args.dim is None else args.dim
    kw = {k: getattr(args, k) for k in given}
    kw["dim"] = dim
    kw.setdefault("convention", "3d" if dim == 3 else None)
    if args.radius is not None:
        kw["radius_range"] = (args.radius, args.radius)
    return ContactModel(**kw, date=datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"))


def run(args) -> int:
    from simulators.io import atomic_open

    from ..export import export_text
    from .packing_io import check_outputs

    check_outputs({"run_dir": args.run_dir}, output=args.output)
    model = _model(args)
    text = export_text(model, args.to)
    obj = {"to": args.to, "model": model.as_dict()}
    if args.output:
        with atomic_open(args.output) as fh:
            fh.write(text)
        obj["file"] = args.output
        emit(args, obj, f"wrote {args.output} ({args.to}): Kn = {model.kn:.10g} N/m, Ks = {model.ks:.10g} N/m"
                        + (" per unit thickness" if model.dim == 2 else ""))
    else:
        obj["text"] = text
        emit(args, obj, text)
    return 0
