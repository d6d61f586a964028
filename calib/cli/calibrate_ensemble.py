"""``stiffcal calibrate --seeds 1-8 [--workers N]``: the ensemble branch of the calibrate command."""

from __future__ import annotations

import sys
from pathlib import Path

from .common import emit, progress_for


def free_dir(base: Path) -> Path:
    """``base``, or ``base-2``, ``base-3``... : the first that holds no ensemble yet (no -o given)."""
    from ..ensemble import is_ensemble

    k, p = 1, base
    while is_ensemble(p) or (p / "history.csv").exists():
        k += 1
        p = base.with_name(f"{base.name}-{k}")
    return p


def run_ensemble_command(args, settings, seeds, case, out: Path, target_sd=None) -> int:
    """Run (or resume) the ensemble in ``out``; print its table or JSON; the exit status."""
    from ..ensemble import run_ensemble
    from ..ensemble_report import record, text, write
    from ..errors import UsageError

    if getattr(args, "to", None):
        raise UsageError("--to writes one run's contact model; with --seeds export a seed's run "
                         "(stiffcal export DIR/seed-K --to CODE) or the material answer from ensemble.json")
    from ..ensemble import check_workers

    workers = 1 if getattr(args, "workers", None) is None else check_workers(args.workers)
    bar = progress_for(args)
    try:
        er = run_ensemble(settings, seeds, out, workers=workers, case=case, progress=bar,
                          probe=getattr(args, "sensitivity", "method") == "probe")
    except KeyboardInterrupt:
        bar.close()
        print(f"stiffcal calibrate: interrupted; continue with stiffcal calibrate --resume {out}", file=sys.stderr)
        return 130
    finally:
        bar.close()
    rec = record(er, settings, out)
    if er.interrupted:
        print(f"stiffcal calibrate: {er.message}", file=sys.stderr)
        if args.json:
            emit(args, rec, "")
        return 130
    m = er.material
    if target_sd is not None and m is not None and m.sensitivity.get("available"):
        from ..sensitivity import propagate

        rec["target_intervals"] = propagate(m.sensitivity, *target_sd)
    rec["files"] = {"report": str(write(rec, out))}
    if (out / "ensemble.png").exists():
        rec["files"]["figure"] = str(out / "ensemble.png")

    def body() -> str:
        from ..sensitivity import interval_lines

        t = text(rec)
        if rec.get("target_intervals"):
            t += "\nmaterial " + "\n".join(interval_lines(rec["target_intervals"]))
        return t

    emit(args, rec, body)
    if er.failures:
        return 1
    return 0 if er.success else 3
