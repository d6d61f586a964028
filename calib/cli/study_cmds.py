"""``stiffcal study``: the paper's parameter studies as commands.

* ``study porosity`` (Figs. 4 and 6): packings compacted with initial friction 0..1.
* ``study ratio`` (Fig. 7): one packing tested with Ks/Kn 0.1..1.
* ``study psd`` (Fig. 8): the size distributions of Table 2.
* ``study packing-fit`` (Fig. 10): the packing parameter against initial friction, fitted.

Each writes a CSV table (resumable) and PNG figures to ``-o DIR`` and prints its table.
"""

from __future__ import annotations

from pathlib import Path

from .common import add_json, parse_floats, subparser

#: Sizes and point lists of the default and ``--quick`` runs.
DEFAULTS = {"n2": 1833, "n3": 2000, "radius2": 0.1, "radius3": 0.25}
QUICK = {"n2": 600, "n3": 500}
FRICTIONS = "0,0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9,1.0"
QUICK_FRICTIONS = "0,0.25,0.5,0.75,1.0"
RATIOS = "0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9,1.0"
QUICK_RATIOS = "0.1,0.4,0.7,1.0"
SPECIMENS = "1,2,3,4,5,6,7,8"
QUICK_SPECIMENS = "1,4,6,8"


def _common(q, dims_help: str) -> None:
    q.add_argument("--simulator", default="numba", help="simulator of the DEM column (default numba)")
    q.add_argument("--packer", default=None,
                   help="simulator that compacts the packings (default: --simulator if it can, else numba)")
    q.add_argument("--dim", type=int, action="append", choices=(2, 3), help=dims_help)
    q.add_argument("--n2", type=int, default=None, help=f"discs per 2D packing (default {DEFAULTS['n2']}, "
                                                        f"quick {QUICK['n2']})")
    q.add_argument("--n3", type=int, default=None, help=f"spheres per 3D packing (default {DEFAULTS['n3']}, "
                                                        f"quick {QUICK['n3']})")
    q.add_argument("--seeds", "--seed", dest="seeds", default="1", help="comma-separated seeds (default 1)")
    q.add_argument("--quick", action="store_true", help="small packings and fewer points: a couple of minutes")
    q.add_argument("--workers", type=int, default=1, help="parallel processes (default 1)")
    q.add_argument("--packings", default=None, help="packing cache folder (default OUT/packings)")
    add_json(q)


def _stiffness_opts(q) -> None:
    q.add_argument("--kn", type=float, default=1e8, help="normal contact stiffness of the tests, N/m (default 1e8)")
    q.add_argument("--test-friction", type=float, default=1.0, help="friction of the tests (paper: 1.0)")
    q.add_argument("--no-linear", action="store_true", help="skip the exact linear engine column")


def _radius_opts(q) -> None:
    q.add_argument("--radius2", type=float, default=DEFAULTS["radius2"], help="disc radius, m (default 0.1)")
    q.add_argument("--radius3", type=float, default=DEFAULTS["radius3"], help="sphere radius, m (default 0.25)")


def register(sub) -> None:
    p = sub.add_parser("study", help="parameter studies of the paper (Section 3-4)")
    ss = p.add_subparsers(dest="study", metavar="STUDY")
    files = ("Writes a CSV table (one row a point, written as soon as known; a rerun skips the points "
             "already there) and PNG figures to -o DIR.")
    q = subparser(ss, "porosity", "vertical stiffness against porosity, initial friction 0..1 (Figs. 4, 6)",
                  "stiffcal study porosity --quick --workers 2 -o runs/porosity",
                  description="Compact packings with initial friction 0..1 (their porosity: Fig. 4) and compare "
                              "the vertical stiffness C2222 (2D) / C3333 (3D) from DEM (the fixed-lateral slope, a "
                              "constrained modulus), the exact linear engine, the generalised kinematic (Eq. 13) and "
                              "static solutions of each packing and the simplified kinematic (Eq. 21) and static "
                              "closed forms (Fig. 6). " + files)
    _common(q, "repeat for both (default 2 and 3)")
    _stiffness_opts(q)
    q.add_argument("--frictions", default=None, help=f"initial frictions (default {FRICTIONS})")
    q.add_argument("--ratio", type=float, default=0.5, help="Ks/Kn of the tests (default 0.5)")
    _radius_opts(q)
    q.add_argument("-o", "--out", default="runs/study-porosity", help="output directory")
    q.set_defaults(func=_run("porosity"))

    q = subparser(ss, "ratio", "vertical stiffness against Ks/Kn 0.1..1 (Fig. 7)",
                  "stiffcal study ratio --quick --dim 2 -o runs/ratio",
                  description="Test one packing per dimension and seed with Ks/Kn from 0.1 to 1 and compare the "
                              "vertical stiffness from DEM and the analytical solutions (Fig. 7). " + files)
    _common(q, "repeat for both (default 2 and 3)")
    _stiffness_opts(q)
    q.add_argument("--ratios", default=None, help=f"Ks/Kn values (default {RATIOS})")
    q.add_argument("--friction", type=float, default=0.1, help="initial friction of the packings (default 0.1)")
    _radius_opts(q)
    q.add_argument("-o", "--out", default="runs/study-ratio", help="output directory")
    q.set_defaults(func=_run("ratio"))

    q = subparser(ss, "psd", "errors of the kinematic solutions against C_u, Table 2 sizes (Fig. 8)",
                  "stiffcal study psd --quick -o runs/psd",
                  description="Compact packings with the particle-size distributions of Table 2 (diameters "
                              "uniform by number; d50 = 0.18 m; the printed C_u is d60/d10 of that distribution, "
                              "see docs/studies.md) and report the relative errors of the generalised and simplified "
                              "(radius d50/2) kinematic and static solutions against DEM (Fig. 8). " + files)
    _common(q, "repeat for both (default 2, as in the paper)")
    _stiffness_opts(q)
    q.add_argument("--specimens", default=None, help=f"Table 2 specimens (default {SPECIMENS}, quick {QUICK_SPECIMENS})")
    q.add_argument("--friction", type=float, default=0.01, help="initial friction (paper: 0.01)")
    q.add_argument("--ratio", type=float, default=0.5, help="Ks/Kn of the tests (paper: 5e7/1e8)")
    q.add_argument("-o", "--out", default="runs/study-psd", help="output directory")
    q.set_defaults(func=_run("psd"))

    from .study_fit_cmd import register_packing_fit

    register_packing_fit(ss)
    p.set_defaults(func=lambda a: (p.print_help(), 0)[1])


def _run(name: str):
    def run(args) -> int:
        from .study_run import run_stiffness_study

        return run_stiffness_study(name, args)

    return run


# ---------------------------------------------------------------------------------- option checks
def resolve_common(args, default_dims: list[int]) -> dict:
    """Validated dims, sizes, seeds, workers, simulator and packer of a study command."""
    from simulators.registry import get_simulator

    from ..errors import UsageError

    dims = sorted(set(args.dim or default_dims))
    sizes = {}
    for k in ("n2", "n3"):
        v = getattr(args, k)
        v = v if v is not None else (QUICK[k] if args.quick else DEFAULTS[k])
        if v < 10:
            raise UsageError(f"--{k} = {v} must be at least 10 particles")
        sizes[k] = int(v)
    seeds = []
    for s in str(args.seeds).split(","):
        try:
            seeds.append(int(s))
        except ValueError:
            raise UsageError(f"--seeds = {args.seeds!r} must be comma-separated integers") from None
    if args.workers < 1:
        raise UsageError(f"--workers = {args.workers} must be >= 1")
    sim = get_simulator(args.simulator)
    packer = args.packer or (args.simulator if sim.can_pack else "numba")
    psim = get_simulator(packer)
    if not psim.can_pack:
        raise UsageError(f"--packer = {packer!r} cannot compact packings; use numba or pymunk (2D)")
    for d in dims:
        sim.check_dim(d)
        psim.check_dim(d)
    return {"dims": dims, **sizes, "seeds": seeds, "workers": int(args.workers), "simulator": sim.name,
            "packer": psim.name, "out": Path(args.out)}


def floats_in(text: str, name: str, lo: float, hi: float, lo_open: bool = False) -> list[float]:
    """Comma-separated floats, each in ``[lo, hi]`` (``(lo, hi]`` if ``lo_open``)."""
    from ..errors import UsageError

    vals = parse_floats(text, name, tuple(range(1, 201)))
    for v in vals:
        if not ((lo < v if lo_open else lo <= v) and v <= hi):
            rng = f"({lo}, {hi}]" if lo_open else f"[{lo}, {hi}]"
            raise UsageError(f"{name} = {text!r}: value {v!r} is outside {rng}")
    return vals

