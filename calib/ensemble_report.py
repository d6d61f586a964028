"""What an ensemble reports: ``ensemble.json``, the text table and ``ensemble.png``."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from simulators.atomic import atomic_write_text

from .problem import make_target
from .ensemble import REPORT_FILE, EnsembleResult
from .settings import Settings


def record(er: EnsembleResult, s: Settings, out: str | os.PathLike) -> dict:
    """The ``ensemble.json`` object (also ``stiffcal calibrate --seeds ... --json``)."""
    out = Path(out)
    t = make_target(s)
    seeds = []
    for k in er.seeds:
        r = er.per_seed.get(k)
        row = {"seed": k, "run_directory": str((out / f"seed-{k}").resolve())}
        if r is None:
            row.update(success=False, error=er.failures.get(k, ""))
        else:
            h = min(r.history, key=lambda e: e.error) if r.history else None
            row.update(kn=r.x["kn"], ks=r.x["ks"], ratio=r.x["ks"] / r.x["kn"], success=r.success,
                       status=int(r.status), fun=r.fun, nfev=r.nfev, message=r.message,
                       porosity=h.porosity if h else math.nan, contacts=h.contacts if h else 0,
                       warnings=[w["code"] for w in r.warnings])
        seeds.append(row)
    m = er.material
    material = None
    if m is not None:
        material = {"kn": m.x["kn"], "ks": m.x["ks"], "ratio": m.x["ks"] / m.x["kn"], "success": m.success,
                    "status": int(m.status), "message": m.message, "fun": m.fun, "nfev": m.nfev,
                    "method": m.method, "start": {"kn": m.initial.get("kn"), "ks": m.initial.get("ks")},
                    "surrogate": m.surrogate, "jacobian": m.jacobian, "sensitivity": m.sensitivity,
                    "history": [{"kn": h.kn, "ks": h.ks, "E": h.E, "nu": h.nu, "error": h.error, "engine": h.engine}
                                for h in m.history]}
    return {"seeds": list(er.seeds), "success": er.success, "message": er.message,
            "target": {"E": t.E, "nu": t.nu, "convention": t.convention, "dim": t.dim},
            "simulator": s.simulator, "per_seed": seeds, "statistics": er.statistics, "material": material,
            "at_material": er.at_material, "warnings": [dict(w) for w in er.warnings],
            "settings": s.as_dict(), "ensemble_directory": str(out.resolve())}


def write(rec: dict, out: str | os.PathLike) -> Path:
    """``ensemble.json`` (atomically) and ``ensemble.png``; returns the JSON path."""
    out = Path(out)
    path = out / REPORT_FILE
    atomic_write_text(path, json.dumps(_clean(rec), indent=2))
    if rec.get("material") and rec["statistics"].get("kn", {}).get("sd") is not None:
        plot(rec, out / "ensemble.png")
    return path


def _clean(o):
    """JSON-safe: NaN and infinities as null, tuples as lists, numpy scalars as numbers, keys as str."""
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if hasattr(o, "item") and not isinstance(o, (str, bytes)):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def _iv(st: dict, key: str, unit: str = " N/m", fmt: str = ".5g") -> str:
    if st.get("sd") is None:
        return f"{st['mean']:{fmt}}{unit} (one value)"
    lo, hi = st[key]
    return f"[{lo:{fmt}}, {hi:{fmt}}]{unit}"


def text(rec: dict) -> str:
    """The table ``stiffcal calibrate --seeds`` prints."""
    lines = [f"{'seed':>5} {'Kn':>14} {'Ks':>14} {'Ks/Kn':>7} {'evals':>5} {'L':>10}  status"]
    for r in rec["per_seed"]:
        if "kn" not in r:
            lines.append(f"{r['seed']:>5}  FAILED: {r.get('error', '')}")
            continue
        lines.append(f"{r['seed']:>5} {r['kn']:>14.8g} {r['ks']:>14.8g} {r['ratio']:>7.4f} {r['nfev']:>5} "
                     f"{r['fun']:>10.3e}  {'converged' if r['success'] else 'NOT converged'}")
    st = rec["statistics"]
    if st.get("kn", {}).get("n", 0) >= 1:
        n = st["kn"]["n"]
        for q, name in (("kn", "Kn"), ("ks", "Ks"), ("ratio", "Ks/Kn")):
            v = st[q]
            unit = "" if q == "ratio" else " N/m"
            sd = "" if v["sd"] is None else f", sd {v['sd']:.4g}{unit} ({100 * v['cv']:.2f}%)"
            lines.append(f"{name:>5}: mean {v['mean']:.6g}{unit}{sd} over {n} seeds; 95% CI of the mean "
                         f"{_iv(v, 'ci95', unit)}; 95% prediction (one more seed) {_iv(v, 'pi95', unit)}")
    m = rec.get("material")
    if m:
        lines.append(f"material (the stiffnesses whose mean E*, nu* over the seeds meet the target; {m['method']} "
                     f"method from the mean answer): Kn = {m['kn']:.8g} N/m, Ks = {m['ks']:.8g} N/m "
                     f"(Ks/Kn = {m['ratio']:.4f}), L = {m['fun']:.3g}, {m['nfev']} ensemble evaluation(s)"
                     + ("" if m["success"] else f"; NOT converged: {m['message']}"))
        if st["kn"].get("material_ci95"):
            lo, hi = st["kn"]["material_ci95"]
            lo2, hi2 = st["ks"]["material_ci95"]
            lines.append(f"       95% interval of the material's Kn [{lo:.6g}, {hi:.6g}], Ks [{lo2:.6g}, {hi2:.6g}] N/m "
                         f"(t with {st['kn']['n'] - 1} degrees of freedom, sd of the seeds / sqrt({st['kn']['n']}))")
        at = rec["at_material"]
        t = rec["target"]
        if at:
            e, nu = at["E"], at["nu"]
            lines.append(f"at the material stiffnesses: E* = {e['mean']:.6g} Pa mean (target {t['E']:.6g}), sd "
                         f"{e['sd']:.4g} ({100 * e['cv']:.2f}%), seeds {e['min']:.6g} .. {e['max']:.6g}")
            if t["nu"] is not None:
                lines.append(f"                              nu* = {nu['mean']:.5f} mean (target {t['nu']:.5g}), "
                             f"sd {nu['sd']:.4g} ({100 * nu['cv']:.2f}%), seeds {nu['min']:.5f} .. {nu['max']:.5f}")
        from .sensitivity import sensitivity_lines

        lines += ["material " + ln if i == 0 else ln for i, ln in enumerate(sensitivity_lines(m["sensitivity"]))]
    lines.append(rec["message"])
    lines += [f"warning ({w['code']}): {w['message']}" for w in rec["warnings"]]
    lines.append(f"ensemble directory: {rec['ensemble_directory']}")
    return "\n".join(lines)


def plot(rec: dict, path: str | os.PathLike) -> Path:
    """Two panels: the per-seed (Kn, Ks) with the material answer and its interval; E*/E and
    nu*/nu of every seed at the material stiffnesses."""
    from .figures import pyplot, save_figure

    plt = pyplot()
    rows = [r for r in rec["per_seed"] if "kn" in r and r["success"]]
    st, m, t = rec["statistics"], rec["material"], rec["target"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    a.plot([r["kn"] for r in rows], [r["ks"] for r in rows], "o", color="C0", label="per-seed answers")
    for r in rows:
        a.annotate(str(r["seed"]), (r["kn"], r["ks"]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    a.plot([st["kn"]["mean"]], [st["ks"]["mean"]], "x", color="0.3", ms=8, label="mean of the answers")
    if st["kn"].get("material_ci95"):
        (l1, h1), (l2, h2) = st["kn"]["material_ci95"], st["ks"]["material_ci95"]
        a.errorbar([m["kn"]], [m["ks"]], xerr=[[m["kn"] - l1], [h1 - m["kn"]]], yerr=[[m["ks"] - l2], [h2 - m["ks"]]],
                   fmt="s", color="C3", capsize=4, label="material answer, 95% CI")
        (p1, q1), (p2, q2) = st["kn"]["pi95"], st["ks"]["pi95"]
        a.add_patch(plt.Rectangle((p1, p2), q1 - p1, q2 - p2, fill=False, ls="--", color="0.5",
                                  label="95% prediction (one more seed)"))
    a.set_xlabel("Kn (N/m)")
    a.set_ylabel("Ks (N/m)")
    a.set_title(f"{len(rows)} seeds", fontsize=9)
    a.legend(fontsize=7)
    at = rec["at_material"]
    if at:
        ks = sorted(at["per_seed"], key=int)
        b.axhline(1.0, color="k", lw=0.8)
        b.plot([int(k) for k in ks], [at["per_seed"][k]["E"] / t["E"] for k in ks], "o", color="C0", label="E*/E")
        if t["nu"] is not None:
            b.plot([int(k) for k in ks], [at["per_seed"][k]["nu"] / t["nu"] for k in ks], "s", color="C1",
                   label=r"$\nu$*/$\nu$")
        from matplotlib.ticker import MaxNLocator

        b.xaxis.set_major_locator(MaxNLocator(integer=True))
        b.set_xlabel("seed")
        b.set_ylabel("measured / target at the material stiffnesses")
        b.set_title("one specimen of this size around the target", fontsize=9)
        b.legend(fontsize=8)
    for ax in (a, b):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)
