"""``stiffcal calibrate``: find Kn, Ks for a target E and nu through any simulator plugin."""

from __future__ import annotations

from pathlib import Path

from .common import add_json, emit, progress_for, subparser

EXAMPLE = """stiffcal calibrate                                   # built-in default case (2D, ~600 discs)
  stiffcal calibrate --simulator numba --dim 2 --E 1e7 --nu 0.2 --method scaled -o runs/a
  stiffcal calibrate --case paper-1 -o runs/case1       # Section 4.4, case 1 (Table 3)
  stiffcal calibrate --config run.toml
  stiffcal calibrate --resume runs/a                    # continue an interrupted run"""


from ..export import WRITERS as EXPORT_WRITERS
from ..method_specs import METHOD_SPECS, method_option_fields


def register(sub) -> None:
    p = subparser(sub, "calibrate", "calibrate Kn, Ks to a target E and nu", EXAMPLE,
                  description="Hybrid calibration (Qu et al. 2019, Section 4): analytical first guess "
                              "(Eqs. 29-30 derived), then DEM evaluations by the paper's modified gradient "
                              "descent (--method paper, Eqs. 35-41) or by the scaling method (--method "
                              "scaled). Every evaluation is appended to DIR/history.csv at once; Ctrl-C "
                              "leaves a directory that --resume continues. Exit status: 0 converged, 3 not "
                              "converged (the best point is reported), 2 bad input, 1 run failure, 130 "
                              "interrupted (resumable).")
    g = p.add_argument_group("what to run")
    g.add_argument("--case", help="a preset: default, paper-1, paper-2, paper-3, paper-4")
    g.add_argument("--config", help="TOML file of settings (same names as the options, with _)")
    g.add_argument("--resume", metavar="DIR", help="continue the run in DIR (its settings are used)")
    g.add_argument("-o", "--out", metavar="DIR",
                   help="run directory (default runs/<case or 'calibrate'>, or -2, -3... if that holds a run)")
    g.add_argument("--simulator", help="simulator plugin name (see 'stiffcal plugins'); default numba")
    g.add_argument("--seeds", metavar="SEEDS",
                   help="ensemble: one generated packing and one calibration per seed (e.g. 1-8 or 1,3,5; TOML key "
                        "seeds) in DIR/seed-K, then the stiffnesses whose mean E*, nu* over the seeds meet the "
                        "target, with the spread and 95%% intervals (DIR/ensemble.json; docs/uncertainty.md)")
    g.add_argument("--workers", type=int, metavar="N",
                   help="with --seeds: parallel processes (default 1; the numbers do not depend on it)")
    g.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="engine option, repeatable (as for 'stiffcal test'; merged over the TOML options table)")
    t = p.add_argument_group("target")
    t.add_argument("--dim", type=int, choices=(2, 3))
    t.add_argument("--E", type=float, help="target Young's modulus, Pa")
    t.add_argument("--nu", type=float, help="target Poisson's ratio (omit with --E-only)")
    t.add_argument("--E-only", action="store_true", help="calibrate E alone (beta1 = 1, beta2 = 0)")
    t.add_argument("--convention", choices=("paper", "intrinsic", "plane-strain"),
                   help="2D convention of E and nu (default paper)")
    t.add_argument("--beta1", type=float)
    t.add_argument("--beta2", type=float)
    m = p.add_argument_group("method")
    m.add_argument("--method", choices=tuple(METHOD_SPECS),
                   help="; ".join(f"{m.name}: {m.description}" for m in METHOD_SPECS.values()))
    m.add_argument("--mode", choices=("retest", "recompact"))
    m.add_argument("--surrogate", metavar="NAME",
                   help="engine that searches while --simulator judges (two-stage, calib/twostage.py): "
                        "'auto' (default: linear for a dynamic simulator in retest mode), 'none' (the "
                        "method on --simulator alone) or a simulator name")
    m.add_argument("--estimate", choices=("fit", "packing", "parameter"),
                   help="contact density of the first guess: Fig. 10 fit, the actual packing, or --packing-parameter")
    m.add_argument("--packing-parameter", type=float, help="1/((1-phi) Nc_bar) for --estimate parameter")
    m.add_argument("--guess-convention", choices=("paper", "intrinsic", "plane-strain"))
    m.add_argument("--tol", type=float, help="stop when L (Eq. 35) < tol (default 1e-4)")
    for meth in METHOD_SPECS.values():
        for o in meth.options:
            m.add_argument("--" + o.field.replace("_", "-"), type=float, help=f"{o.help} (--method {meth.name})")
    m.add_argument("--max-evals", type=int)
    k = p.add_argument_group("packing and tests")
    k.add_argument("--packing", help="calibrate on this packing file (retest mode): a stiffcal .npz, or any "
                                     "format 'stiffcal test' reads (LAMMPS data/dump, YADE, PFC CSV, text); "
                                     "its dimension sets --dim and a .npz's confining stress sets --stress")
    k.add_argument("--box", help="with a --packing format that holds no walls: xmin,xmax,ymin,ymax[,zmin,zmax], m")
    k.add_argument("--n", type=int, help="number of particles")
    k.add_argument("--radius", type=float, help="particle radius (rmin with --rmax), m")
    k.add_argument("--rmax", type=float, help="maximum radius of a uniform size distribution, m")
    k.add_argument("--initial-friction", type=float)
    k.add_argument("--stress", type=float, help="confining stress, Pa")
    k.add_argument("--seed", type=int)
    k.add_argument("--friction", type=float, help="test friction")
    k.add_argument("--strain", type=float, help="axial strain of the tests")
    o = p.add_argument_group("output")
    o.add_argument("--to", action="append", default=[], metavar="CODE", choices=sorted(EXPORT_WRITERS),
                   help="also write the calibrated contact model for this code into the run directory "
                        f"(contact_model.<ext>; repeatable: {', '.join(sorted(EXPORT_WRITERS))}), as "
                        "'stiffcal export' does")
    o.add_argument("--target-sd", metavar="E_SD,NU_SD",
                   help="standard deviations of the target E (Pa) and nu (e.g. a lab's error bars): print the "
                        "95%% intervals of Kn and Ks they imply through the sensitivities (first order); "
                        "one number with --E-only")
    o.add_argument("--sensitivity", choices=("method", "probe"),
                   help="print dKn/dE, dKn/dnu, dKs/dE, dKs/dnu (always in --json) from: 'method' (the default "
                        "Jacobian) the method's own, no extra evaluation; 'probe' central differences at the answer "
                        "(4 extra evaluations of the surrogate in a two-stage run, else of --simulator; "
                        "docs/uncertainty.md)")
    o.add_argument("--verbose", dest="details", action="store_true",
                   help="also print every surrogate evaluation of a two-stage run and the sensitivities")
    o.add_argument("--scan", action="store_true",
                   help="after calibrating, scan nu* over Ks/Kn at E* = E for every branch that meets the target "
                        "(as 'stiffcal scan DIR'; writes DIR/scan.json, scan.png and warns when there are several)")
    from .scan_cmd import add_scan_options

    add_scan_options(o)
    add_json(p)
    p.set_defaults(func=run)


_FIELDS = ("simulator", "dim", "E", "nu", "convention", "beta1", "beta2", "method", "surrogate", "mode", "estimate",
           "packing_parameter", "guess_convention", "tol", "max_evals", "packing", "n", "radius", "rmax",
           "initial_friction", "stress", "seed", "friction", "strain") + method_option_fields()


def settings_from_args(args):
    """Merge preset < config file < command-line options into Settings."""
    from ..errors import UsageError
    from ..settings import PRESETS, Settings, from_preset, load_config
    from .sim_cmds import _parse_options

    if args.E_only and args.nu is not None:
        raise UsageError(f"--nu {args.nu} and --E-only contradict each other: --E-only calibrates E alone")
    base: dict = {}
    if args.config:
        base = load_config(args.config)
        for k in ("seeds", "workers"):  # ensemble keys: not settings of one calibration
            if k in base and getattr(args, k, None) is None:
                setattr(args, k, base[k])
            base.pop(k, None)
    case = args.case or base.pop("case", None)
    given = [f for f in _FIELDS if getattr(args, f, None) is not None]
    if case is None and not args.config and not given and not args.option and not args.E_only:
        case = "default"
    over = {k: v for k, v in base.items() if k != "case"}
    for f in given:
        over[f] = getattr(args, f)
    if args.option:
        opts = base.get("options", {})
        if not isinstance(opts, dict):
            raise UsageError(f"options = {opts!r} in {args.config!r} must be a table of engine options")
        over["options"] = {**opts, **_parse_options(args.option)}
    if args.box is not None:
        from .common import parse_floats

        over["box"] = parse_floats(args.box, "--box", (4, 6))
    if over.get("box") is not None and not over.get("packing"):
        raise UsageError(f"--box {over['box']} gives the walls of an imported --packing; a generated specimen's "
                         "walls follow from --n and the compaction: drop --box or give --packing")
    from ..inputs import packing_file_settings

    over = packing_file_settings(over, "--stress")
    if args.E_only:
        over.update(nu=None, beta1=1.0, beta2=0.0)
    if case is not None:
        return from_preset(case, **over), case
    merged = {**PRESETS["default"], **over}
    return Settings(**merged), None


def _free_dir(base: Path) -> Path:
    """``base``, or ``base-2``, ``base-3``... : the first that holds no run yet (no -o given)."""
    k, p = 1, base
    while (p / "history.csv").exists():
        k += 1
        p = base.with_name(f"{base.name}-{k}")
    return p


#: Options that --resume does not take (the run's own settings are used).
_NOT_WITH_RESUME = ("case", "config", "out", "E_only", "option", "box", "seeds") + _FIELDS


def _export(rundir, codes: list[str], converged: bool) -> list[str]:
    """``contact_model.<ext>`` for each code of ``--to`` (nothing if the run did not converge)."""
    import sys

    from simulators.atomic import atomic_write_text

    from ..export import EXTENSIONS, export_text
    from ..export_run import model_from_run

    if not converged:
        print("stiffcal calibrate: not converged: no contact model written (--to)", file=sys.stderr)
        return []
    model = model_from_run(rundir.path)
    out = []
    for code in dict.fromkeys(codes):
        path = rundir.path / f"contact_model.{EXTENSIONS[code]}"
        atomic_write_text(path, export_text(model, code))
        out.append(str(path))
    return out


def _write_files(rundir, result, last, settings, case) -> dict:
    """:func:`write_run_files`; a file that cannot be written is said with how to finish the run."""
    from simulators.errors import OutputError

    from ..errors import RunDirectoryError
    from ..runfiles import write_run_files

    try:
        return write_run_files(rundir, result, last, settings, case)
    except OutputError as exc:
        raise RunDirectoryError(f"{exc}; the history is kept: once it can be written, stiffcal calibrate "
                                f"--resume {rundir.path} writes the result without running again") from None


def _target_sd(text: str | None, e_only: bool) -> tuple[float, float] | None:
    """``--target-sd E_SD,NU_SD`` as two standard deviations >= 0 (None if not given)."""
    if text is None:
        return None
    import math

    from ..errors import UsageError
    from .common import parse_floats

    vals = parse_floats(text, "--target-sd", (1, 2) if e_only else (2,))
    if not all(math.isfinite(v) and v >= 0 for v in vals):
        raise UsageError(f"--target-sd = {text!r}: standard deviations must be finite and >= 0")
    return vals[0], (vals[1] if len(vals) > 1 else 0.0)


def _check_arguments(args) -> None:
    """Refuse option values and combinations that no run could use, before anything is read or made."""
    from ..ensemble import check_workers
    from ..errors import UsageError
    from .scan_cmd import given_scan_options

    if args.workers is not None:
        check_workers(args.workers)
    if not args.scan and (extra := given_scan_options(args)):
        raise UsageError(f"{', '.join(extra)} set(s) the uniqueness scan; give --scan too (or drop it)")


def run(args) -> int:
    from simulators.registry import get_simulator

    from ..calibrate import check_settings, run_calibration
    from ..problem import make_target
    from ..errors import UsageError
    from ..result import Status
    from ..runfiles import result_record
    from ..rundir import RunDirectory
    from ..settings import LEGACY_DEFAULTS, settings_from_dict

    _check_arguments(args)
    if args.resume:
        extra = [f for f in _NOT_WITH_RESUME if getattr(args, f, None) not in (None, False, [])]
        if extra:
            flags = ", ".join("--" + f.replace("_", "-") for f in extra)
            raise UsageError(f"--resume {args.resume} continues the run with its own settings; {flags} "
                             "would be ignored: drop them, or start a new run with -o")
        from ..ensemble import is_ensemble, read_config

        if is_ensemble(args.resume):
            from .calibrate_ensemble import run_ensemble_command

            settings, seeds, case = read_config(args.resume)
            return run_ensemble_command(args, settings, seeds, case, Path(args.resume),
                                        _target_sd(getattr(args, "target_sd", None), settings.nu is None))
        rundir = RunDirectory(args.resume)
        cfg = rundir.read_config()
        stored = cfg["settings"] if "version" in cfg else {**LEGACY_DEFAULTS, **cfg["settings"]}
        settings = settings_from_dict(stored, str(rundir.config_file))
        case = cfg.get("case")
        rundir.check_inputs(cfg)  # a changed packing is named as such, before its content is read
    else:
        settings, case = settings_from_args(args)
        if args.seeds is not None:
            from .calibrate_ensemble import free_dir, run_ensemble_command

            if args.seed is not None:
                raise UsageError(f"--seed {args.seed} and --seeds {args.seeds} contradict each other: --seeds "
                                 "runs one calibration per seed")
            out = Path(args.out) if args.out else free_dir(Path("runs") / f"{case or 'calibrate'}-ensemble")
            return run_ensemble_command(args, settings, args.seeds, case, out,
                                        _target_sd(getattr(args, "target_sd", None), settings.nu is None))
        if args.workers is not None and not args.scan:
            raise UsageError("--workers runs the seeds of an ensemble (or a --scan) in parallel; give --seeds too")
        out = Path(args.out) if args.out else _free_dir(Path("runs") / (case or "calibrate"))
        rundir = RunDirectory(out)
        rundir.check_new()
    sim = get_simulator(settings.simulator)
    settings, _ = check_settings(settings, sim)  # refuse bad input before the run directory exists
    target_sd = _target_sd(getattr(args, "target_sd", None), settings.nu is None)
    if args.scan:
        from .scan_cmd import ratios_from, scan_engine

        scan_ratios, scan_sim = ratios_from(args), scan_engine(args)
        if settings.nu is None:
            raise UsageError("--scan looks for every Ks/Kn that meets the target nu; an E-only calibration has none")

    outer = progress_for(args, position=0)
    inner = progress_for(args, position=1)
    total = settings.max_evals

    def on_eval(ev, res, cached):
        outer("calibrate: evaluations", ev.index + 1, total)
        outer.postfix(Kn=f"{ev.kn:.4g}", Ks=f"{ev.ks:.4g}", E=f"{ev.E:.4g}", nu=f"{ev.nu:.4f}",
                      L=f"{ev.error:.2e}", **({"cached": "yes"} if cached else {}))

    outer("calibrate: evaluations", 0, total)
    try:
        result, last = run_calibration(settings, sim, rundir, inner, on_eval, case=case,
                                       probe=args.sensitivity == "probe", new_run=not args.resume)
    except KeyboardInterrupt:  # before the first judged evaluation
        import sys

        outer.close()
        inner.close()
        more = f"; continue with stiffcal calibrate --resume {rundir.path}" if rundir.holds_run() else ""
        print(f"stiffcal calibrate: interrupted before the first evaluation finished{more}", file=sys.stderr)
        return 130
    finally:
        outer.close()
        inner.close()
    if result.status is Status.INTERRUPTED:
        import sys

        print(f"stiffcal calibrate: {result.message}", file=sys.stderr)
        if args.json:
            emit(args, result_record(result, settings, rundir), "")
        return 130
    d = _write_files(rundir, result, last, settings, case)
    if args.to:
        d["files"] = {"contact_model": _export(rundir, args.to, result.success)}
    if args.scan and result.success:
        from ..uniqueness_run import SCAN_CODES, scan_run_directory

        sr, files = scan_run_directory(rundir.path, engine=scan_sim, ratios=scan_ratios,
                                       workers=args.workers or 1, progress=progress_for(args), rundir=rundir)
        d["warnings"] = [w for w in d["warnings"] if w["code"] not in SCAN_CODES] + sr.warnings
        d["scan"] = {**sr.as_dict(), "files": files}
    from ..sensitivity import propagate

    sens = result.sensitivity
    if target_sd is not None and sens.get("available"):
        d["target_intervals"] = propagate(sens, *target_sd)

    def text() -> str:
        verbose = bool(getattr(args, "details", False) or getattr(args, "verbose", 0))
        return report_text(result, d, settings, rundir, verbose=verbose,
                           sensitivity=verbose or args.sensitivity is not None or target_sd is not None)

    emit(args, d, text)
    return 0 if result.success else 3


_HEAD = (f"{'eval':>4} {'engine':<8} {'Kn':>14} {'Ks':>14} {'E*':>14} {'nu*':>8} {'E err':>8} {'nu err':>8} "
         f"{'L':>10}")


def _row(h, engine: str) -> str:
    """One evaluation as a line of the table under :data:`_HEAD`."""
    return (f"{h.index:>4} {engine:<8} {h.kn:>14.8g} {h.ks:>14.8g} {h.E:>14.8g} {h.nu:>8.4f} "
            f"{h.E_error:>8.4f} {h.nu_error:>8.4f} {h.error:>10.3e}")


def _stage_row(stage: dict, engine: str) -> str:
    """A two-stage run's surrogate stage as one line: where its search ended (errors against the
    stage's own, corrected target, so none are shown)."""
    return (f"{'-':>4} {engine:<8} {stage['kn']:>14.8g} {stage['ks']:>14.8g} {stage['surrogate_E']:>14.8g} "
            + (f"{stage['surrogate_nu']:>8.4f}" if stage.get("surrogate_nu") is not None else f"{'':>8}")
            + f"  searched: {stage['surrogate_evaluations']} steps")


def report_text(result, record: dict, settings, rundir, *, verbose: bool = False, sensitivity: bool = False) -> str:
    """The text ``stiffcal calibrate`` prints: the evaluations (each with its engine), the outcome,
    the answer, the first guess, the warnings and the run directory; ``sensitivity`` adds the
    sensitivities (and the ``--target-sd`` intervals if ``record`` has them), ``verbose`` also every
    surrogate evaluation of a two-stage run instead of one line per stage.

    Parameters
    ----------
    result : CalibrationResult
    record : dict
        The result record (:func:`calib.runfiles.write_run_files`): ``warnings``, and
        ``target_intervals``, ``files`` when made.
    settings : Settings
    rundir : RunDirectory
        Its history holds the surrogate's rows (``verbose``).
    """
    from ..problem import make_target
    from ..sensitivity import interval_lines, sensitivity_lines

    judge = settings.simulator
    sur = result.surrogate or {}
    stages = sur.get("stages", [])
    sur_engine = next((h.engine for h in (rundir.read_history() if stages or verbose else [])
                       if h.engine and h.engine != judge), "surrogate")
    lines = [_HEAD]
    if verbose:
        lines += [_row(h, h.engine or judge) for h in rundir.read_history()] or \
            [_row(h, h.engine or judge) for h in result.history]
    else:
        for k, h in enumerate(result.history):
            if k < len(stages):
                lines.append(_stage_row(stages[k], sur_engine))
            lines.append(_row(h, h.engine or judge))
    lines.append(result.message if result.success else f"NOT converged: {result.message}")
    t = make_target(settings)
    what = f"E = {t.E:.6g} Pa" + (f", nu = {t.nu:.6g}" if t.nu is not None else " (E only)")
    lines.append(f"answer: Kn = {result.x['kn']:.8g} N/m, Ks = {result.x['ks']:.8g} N/m "
                 f"(Ks/Kn = {result.x['ks'] / result.x['kn']:.4f}) for {what} ({t.convention!r} convention); "
                 f"{result.nfev} {judge} evaluation(s), {result.method} method, {result.mode} mode")
    lines.append(f"first guess: Kn0 = {result.initial['kn']:.8g}, Ks0 = {result.initial['ks']:.8g} from "
                 f"{result.initial['estimate']} ({result.initial['convention']} convention)")
    if result.initial.get("note"):
        lines.append("note: " + result.initial["note"])
    lines += [f"warning ({w['code']}): {w['message']}" for w in record["warnings"]]
    if sensitivity:
        lines += sensitivity_lines(result.sensitivity)
        if record.get("target_intervals"):
            lines += interval_lines(record["target_intervals"])
    if record.get("files"):
        lines.append("contact model written: " + ", ".join(record["files"]["contact_model"]))
    lines.append(f"run directory: {rundir.path}")
    return "\n".join(lines)
