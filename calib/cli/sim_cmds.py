"""``stiffcal pack | test``: make a compacted packing, run the two small-strain tests on one.

``pack`` generates a random assembly and compacts it isotropically with servo walls (Section
3.2 of Qu et al. 2019), or with ``--from FILE`` converts a packing made by another code (LAMMPS,
YADE, PFC, text: :mod:`simulators.io`) into a stiffcal ``.npz``; ``test`` runs the
constant-confinement and fixed-lateral tests on a packing of any of those formats and converts
the two slopes to E and nu (Eqs. 24-27, 2D in ``--convention``), also giving nu directly from the
lateral strain.
"""

from __future__ import annotations

import argparse
import contextlib
import os

from .common import add_json, add_notes, emit, progress_for, subparser
from .packing_io import add_import_options, check_output_dir, check_output_files, load_cli_packing, write_packing_files

#: ``pack`` options that only make sense when generating (default None so ``--from`` can refuse them).
_GENERATION = {"n": 1833, "radius": 0.1, "rmax": None, "psd": None, "porosity": None, "seed": 1,
               "max_steps": 2_000_000}


def _engine_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--simulator", default="numba", help="registered simulator to use (default: numba)")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="engine option, repeatable (numba: dt_safety, mass_scale, neighbour, skin, "
                        "threads, load_time, ...; see docs/dem.md)")


def register(sub) -> None:
    """Add ``pack`` and ``test`` to the ``stiffcal`` subparsers."""
    p = subparser(sub, "pack", "generate a random assembly and compact it to a confining stress, or convert "
                  "another code's packing (--from)",
                  "stiffcal pack --dim 2 --n 1833 --radius 0.1 --friction 0.1 --stress 1e6 --kn 1e8 "
                  "--ks 5e7 --seed 1 -o p.npz\n  stiffcal pack --from specimen.data --stress 1e6 -o specimen.npz")
    p.add_argument("--from", dest="from_file", metavar="FILE",
                   help="convert this packing (LAMMPS data or dump, YADE text, PFC CSV, x y [z] r text; format "
                        "read from the content) instead of generating one; needs --stress, and --box when the "
                        "file has no box. Generation options are refused")
    p.add_argument("--dim", type=int, choices=(2, 3),
                   help="2 (discs, unit thickness) or 3 (spheres) (default 2; with --from: from the file)")
    p.add_argument("--box", help="with --from: wall positions xmin,xmax,ymin,ymax[,zmin,zmax], m; overrides the "
                        "file's box (write --box=-4,4,-4,4 when the first value is negative)")
    p.add_argument("--n", type=int, help="number of particles (default 1833)")
    p.add_argument("--radius", type=float, help="radius of monodisperse particles, m (default 0.1)")
    p.add_argument("--rmax", type=float, help="radii uniform in [--radius, --rmax] instead of monodisperse, m")
    p.add_argument("--psd", metavar="R1:P1,R2:P2,...",
                   help="radii from a cumulative size distribution by number (radius m : fraction passing, "
                        "from 0 to 1), e.g. 0.04:0,0.09:0.5,0.16:1")
    p.add_argument("--friction", type=float,
                   help="initial friction coefficient of the compaction, sets the porosity (default 0.1)")
    p.add_argument("--stress", type=float,
                   help="isotropic confining stress, Pa (default 1e6; with --from: required, the stress the "
                        "imported packing is held at)")
    p.add_argument("--kn", type=float, help="normal contact stiffness, N/m (default 1e8; with --from: the "
                        "stiffness the packing was made with, default estimated from its overlaps and --stress)")
    p.add_argument("--ks", type=float, help="tangential contact stiffness, N/m (default 5e7; with --from: Kn/2)")
    p.add_argument("--density", type=float,
                   help="particle density, kg/m^3 (default 2650; with --from: the file's, else 2650)")
    p.add_argument("--damping", type=float, default=0.7, help="local damping coefficient (default 0.7)")
    p.add_argument("--porosity", type=float, help="porosity of the initial loose cloud (default 0.6 2D, 0.7 3D)")
    p.add_argument("--seed", type=int, help="seed of every random choice (default 1)")
    p.add_argument("--max-steps", type=int, help="compaction step budget (default 2000000)")
    p.add_argument("-o", "--output", required=True,
                   help="packing file to write (stiffcal .npz format, to exactly this name)")
    p.add_argument("--export-text", metavar="PATH", help="also write 'x y [z] r' text with a '# box' header")
    p.add_argument("--export-vtk", metavar="STEM", help="also write STEM_particles.vtk and STEM_contacts.vtk")
    p.add_argument("--export-lammps", metavar="PATH", help="also write a LAMMPS data file (atom_style sphere)")
    _engine_options(p)
    add_json(p)
    p.set_defaults(func=cmd_pack)

    p = subparser(sub, "test", "both small-strain tests on a packing -> E, nu, slopes; CSV + PNG of the curves",
                  "stiffcal test --packing p.npz --kn 1e8 --ks 5e7 --out-dir run1")
    p.add_argument("--packing", required=True,
                   help="packing file: .npz from 'stiffcal pack', LAMMPS data or dump, YADE text, PFC CSV or "
                        "'x y [z] r' text (format read from the content)")
    p.add_argument("--kn", type=float, required=True, help="normal contact stiffness of the test, N/m")
    p.add_argument("--ks", type=float, required=True, help="tangential contact stiffness of the test, N/m")
    p.add_argument("--friction", type=float, default=1.0, help="test friction coefficient (default 1.0)")
    p.add_argument("--strain", type=float, default=5e-4, help="target axial strain (default 5e-4)")
    p.add_argument("--rate", type=float, help="axial strain rate, 1/s (default: the engine's quasi-static rate)")
    add_import_options(p, stress_help="confining stress the walls hold, Pa (default: the packing's own; "
                                      "required for an imported packing)")
    p.add_argument("--wall-kn", type=float, help="wall stiffness, N/m (default: --kn)")
    p.add_argument("--damping", type=float, default=0.7, help="local damping coefficient (default 0.7)")
    p.add_argument("--no-unload", action="store_true", help="skip the unloading branch (Fig. 5 check)")
    p.add_argument("--convention", default="paper", choices=("paper", "intrinsic", "plane-strain"),
                   help="how the 2D E, nu is read (default: paper); ignored in 3D")
    p.add_argument("--out-dir", help="directory for curves.csv and curves.png (default: none written)")
    _engine_options(p)
    add_json(p)
    p.set_defaults(func=cmd_test)


def _parse_options(items: list[str]) -> dict:
    from ..errors import UsageError

    out = {}
    for it in items:
        if "=" not in it:
            raise UsageError(f"--option {it!r} must be KEY=VALUE")
        k, v = it.split("=", 1)
        for conv in (int, float):
            try:
                v = conv(v)
                break
            except ValueError:
                continue
        else:
            v = {"none": None, "true": True, "false": False}.get(v.lower(), v)
        out[k.strip()] = v
    return out


def _psd(text: str):
    from simulators.spec import RadiusSpec

    from ..errors import UsageError

    try:
        pts = [tuple(float(v) for v in item.split(":")) for item in text.split(",")]
        sizes, passing = zip(*pts)
    except ValueError:
        raise UsageError(f"--psd = {text!r} must be radius:fraction pairs separated by commas") from None
    return RadiusSpec("table", sizes=tuple(sizes), passing=tuple(passing))


def cmd_pack(args) -> int:
    vtk = [f"{args.export_vtk}_{k}.vtk" for k in ("particles", "contacts")] if args.export_vtk else []
    check_output_files([("output", args.output), ("export_text", args.export_text),
                        ("export_lammps", args.export_lammps)] + [("export_vtk", f) for f in vtk],
                       {"from": args.from_file})
    packing = _imported(args) if args.from_file else _generated(args)
    files = write_packing_files(packing, args.output, text=args.export_text, vtk=args.export_vtk,
                                lammps=args.export_lammps)
    from simulators.contacts import packing_stats

    st = packing_stats(packing)
    obj = dict(st.as_dict(), files=files, steps=packing.meta.get("steps"), dim=packing.dim,
               engine=packing.meta.get("engine"), wall_time=packing.meta.get("wall_time"))
    if args.from_file:
        obj.update(source=packing.meta.get("source"), format=packing.meta.get("format"), kn=packing.material.kn)
    add_notes(args, obj, packing.material.kn, packing.material.ks, packing.dim)
    vname = "S" if packing.dim == 2 else "V"
    how = (f"imported from {args.from_file} ({packing.meta.get('format')}), Kn {packing.material.kn:.6g} N/m "
           f"({packing.meta.get('kn_source', 'given')})" if args.from_file else f"{packing.meta.get('steps')} steps")
    extra = "".join(f"\nwrote {v if isinstance(v, str) else ', '.join(v)}" for k, v in files.items() if k != "packing")
    emit(args, obj, lambda: (
        f"packing {files['packing']}: {st.n_particles} particles, porosity {st.porosity:.4f}, "
        f"coordination {st.coordination:.3f}, Nc {st.n_contacts}, {vname} {st.volume:.6g} "
        f"m^{packing.dim}, rattlers {st.n_rattlers}, {how}{extra}"))
    return 0


def _generated(args):
    """Compact a new packing per the generation options (their defaults filled in here)."""
    from simulators.packing import Material
    from simulators.registry import get_simulator
    from simulators.spec import PackingSpec, RadiusSpec

    from ..errors import UsageError

    if args.box:
        raise UsageError("--box is only for --from; a generated packing's walls follow from --n and --porosity")
    g = {k: (d if getattr(args, k) is None else getattr(args, k)) for k, d in _GENERATION.items()}
    if g["psd"]:
        radius = _psd(g["psd"])
    elif g["rmax"]:
        radius = RadiusSpec("uniform", g["radius"], g["rmax"])
    else:
        radius = RadiusSpec("mono", g["radius"])
    dim = 2 if args.dim is None else args.dim

    def given(value, default):
        return default if value is None else value

    mat = Material(kn=given(args.kn, 1e8), ks=given(args.ks, 5e7), friction=given(args.friction, 0.1),
                   density=given(args.density, 2650.0), damping=args.damping)
    spec = PackingSpec(dim=dim, n=g["n"], radius=radius, material=mat, stress=given(args.stress, 1e6),
                       initial_porosity=g["porosity"], seed=g["seed"], max_steps=g["max_steps"],
                       options=_parse_options(args.option))
    sim = get_simulator(args.simulator)
    sim.check_dim(dim)
    prog = progress_for(args)
    packing = sim.make_packing(spec, prog)
    prog.close()
    return packing


def _imported(args):
    """``pack --from``: load the foreign packing, refusing the generation options."""
    from ..errors import UsageError

    given = [k for k in _GENERATION if getattr(args, k) is not None]
    if given:
        raise UsageError(f"--{given[0].replace('_', '-')} is for generated packings; drop it with --from "
                         "(the imported packing keeps its particles)")
    packing, _ = load_cli_packing(args.from_file, box=args.box, stress=args.stress, density=args.density,
                                  dim=args.dim)
    if any(v is not None for v in (args.kn, args.ks, args.friction)):
        m = packing.material
        kn = m.kn if args.kn is None else args.kn
        material = m.replace(kn=kn, ks=0.5 * kn if args.ks is None else args.ks, damping=args.damping,
                             friction=m.friction if args.friction is None else args.friction)
        source = "given" if args.kn is not None else packing.meta.get("kn_source")
        packing = packing.replace(material=material, meta=dict(packing.meta, kn_source=source))
    return packing


def _load(args):
    """The packing of ``test``, in any format."""
    packing, _ = load_cli_packing(args.packing, box=args.box, stress=args.stress, density=args.density)
    return packing


def cmd_test(args) -> int:
    from simulators.measure import measure_elastic
    from simulators.registry import get_simulator
    from simulators.spec import TestParams

    check_output_dir("out_dir", args.out_dir, ("curves.csv", "curves.png"), {"packing": args.packing})
    packing = _load(args)
    params = TestParams(kn=args.kn, ks=args.ks, friction=args.friction, damping=args.damping,
                        strain=args.strain, strain_rate=args.rate, stress=args.stress,
                        unload=not args.no_unload, wall_kn=args.wall_kn, options=_parse_options(args.option))
    sim = get_simulator(args.simulator)
    conv = args.convention if packing.dim == 2 else "3d"
    prog = progress_for(args)
    res = measure_elastic(sim, packing, params, conv, prog)
    prog.close()
    obj = res.summary()
    obj["unload_ratio"] = {r.test: (r.slope_unload / r.slope if r.slope_unload is not None else None)
                           for r in (res.constant, res.fixed)}
    from simulators.diagnostics import elastic_warnings

    obj["warnings"] = [w.as_dict() for w in elastic_warnings(res, friction=params.friction, kn=params.kn)]
    add_notes(args, obj, params.kn, params.ks, packing.dim)
    if args.out_dir:
        obj["files"] = _write_curves(res, args.out_dir)
    emit(args, obj, lambda: _text(res, obj))
    return 0


def _text(res, obj) -> str:
    s = res.stats
    conv = f" ({res.convention})" if res.dim == 2 else ""
    lines = [f"E{conv} = {res.E:.6g} Pa, nu = {res.nu:.4f} (Eq. 27), nu_direct = {res.nu_direct:.4f} "
             "(lateral strain)",
             f"slopes: constant stress {res.slope_constant:.6g} Pa, fixed lateral {res.slope_fixed:.6g} Pa, "
             f"n = {res.n:.5f}",
             f"packing: porosity {s.porosity:.4f}, Nc {s.n_contacts}, coordination {s.coordination:.3f}",
             "unload returned: " + ", ".join(f"{k} {'yes' if v else 'no' if v is not None else '-'}"
                                             for k, v in obj["returned"].items())]
    lines += [f"warning ({w['code']}): {w['message']}" for w in obj.get("warnings", ())]
    if "files" in obj:
        lines.append("wrote " + ", ".join(obj["files"].values()))
    return "\n".join(lines)


def _write_curves(res, out_dir: str) -> dict:
    """``curves.csv`` and ``curves.png`` of both tests in ``out_dir`` (:mod:`calib.curves`)."""
    from ..curves import plot_stress_strain, write_curves_csv

    made = not os.path.exists(out_dir)
    try:
        csv = str(write_curves_csv(res, os.path.join(out_dir, "curves.csv")))
        png = str(plot_stress_strain(res, os.path.join(out_dir, "curves.png")))
    except OSError:
        if made:  # a failed command leaves nothing behind: the folder it made, and what it wrote there
            for f in ("curves.csv", "curves.png"):
                with contextlib.suppress(OSError):
                    os.remove(os.path.join(out_dir, f))
            with contextlib.suppress(OSError):
                os.removedirs(out_dir)
        raise
    return {"csv": csv, "png": png}
