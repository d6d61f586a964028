"""Ensemble calibration: one packing per seed, one calibration per packing, one (Kn, Ks) for the material.

A calibration is exact for its packing: another random packing of the same size answers with
other stiffnesses (the default case spreads 1.8% in Kn and 4.7% in Ks over six seeds). An
ensemble turns that scatter into an error bar and into one answer for the material:

1. every seed ``K`` is a complete, ordinary run in ``DIR/seed-K`` (:func:`calib.calibrate.run_calibration`
   and :class:`calib.rundir.RunDirectory`: its own packing, history, result and figures, resumable
   exactly like a single run);
2. the per-seed answers give the mean, the standard deviation, a 95% confidence interval of the
   mean (Student's t, ``n - 1`` degrees of freedom: where the material's value lies) and a 95%
   prediction interval (``mean +- t sd sqrt(1 + 1/n)``: where the answer of one more packing of
   this size would fall);
3. the **material answer** is one more solve: the same method (two-stage when the seeds were)
   on an evaluator whose E*, nu* are the *means* over the seeds' packings, started from the mean
   of the per-seed answers. Not the mean of the answers, because E* and nu* are not linear in
   (Kn, Ks): the mean of the answers gives a mean response off the target by the curvature times
   the spread (Jensen), while a material is characterised by its mean response. Its evaluations
   are kept per seed in ``DIR/ensemble/seed-K/history.csv`` and read back on resume;
4. at the material answer the per-seed E*, nu* show the spread a single specimen of this size
   would have around the target.

Seeds run in parallel worker processes (``workers``; spawned, one numba thread each); every
number is computed in seed order from per-seed results that do not depend on the process, so a
parallel ensemble is bit-identical to a serial one. ``DIR/ensemble.json`` holds the report.
"""

from __future__ import annotations

import json
import logging
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
import numpy as np

from simulators.atomic import atomic_write_text
from simulators.errors import SetupError

from .calibrate import choose_surrogate
from .ensemble_jobs import EnsembleEvaluator, PointJob, Pool, SeedJob, calibrate_seed
from .errors import CalibError, RunDirectoryError
from .methods import METHODS
from .problem import Prepared, make_spec, make_target, make_test_params
from .records import read_json_object
from .result import CalibrationResult, Status
from .rundir import RunDirectory, settings_sha256
from .runlock import LOCK_NAME, RunLock
from .settings import Settings, settings_from_dict

log = logging.getLogger(__name__)

CONFIG_FILE = "ensemble_config.json"
REPORT_FILE = "ensemble.json"


def parse_seeds(value) -> list[int]:
    """Seeds from ``"1-8"``, ``"1,3,5"``, ``"1-4,9"``, a list or an int; sorted, distinct, >= 0."""
    if isinstance(value, bool):
        raise CalibError(f"seeds = {value!r} must be integers like 1-8 or 1,3,5")
    if isinstance(value, int):
        items = [value]
    elif isinstance(value, (list, tuple)):
        items = list(value)
    else:
        items = []
        for part in str(value).replace(" ", "").split(","):
            lo, sep, hi = part.partition("-")
            try:
                a, b = (int(lo), int(hi)) if sep else (int(lo), int(lo))
            except ValueError:
                raise CalibError(f"seeds = {value!r} must be integers like 1-8 or 1,3,5") from None
            if b < a:
                raise CalibError(f"seeds = {value!r}: the range {part} is empty")
            if len(items) + b - a + 1 > MAX_SEEDS:
                raise CalibError(f"seeds = {value!r} names more than {MAX_SEEDS} seeds (one calibration each); "
                                 f"an ensemble of {MAX_SEEDS} is far past where its intervals stop narrowing")
            items += list(range(a, b + 1))
    if not items or any(isinstance(k, bool) or not isinstance(k, int) or k < 0 for k in items):
        raise CalibError(f"seeds = {value!r} must be integers >= 0 like 1-8 or 1,3,5")
    if len(items) > MAX_SEEDS:
        raise CalibError(f"seeds = {value!r} names {len(items)} seeds; at most {MAX_SEEDS}")
    if len(set(items)) != len(items):
        raise CalibError(f"seeds = {value!r} names a seed twice")
    return sorted(items)


def interval(values, centre: float | None = None) -> dict:
    """Mean, standard deviation (n - 1), coefficient of variation and 95% intervals (Student's t).

    ``ci95``: ``centre +- t sem`` (``centre`` defaults to the mean); ``pi95``: ``mean +- t sd
    sqrt(1 + 1/n)``, the prediction interval of one more value. ``None`` for fewer than 2 values.
    """
    from scipy.stats import t as student

    v = np.asarray(values, float)
    n = int(v.size)
    mean = float(v.mean()) if n else math.nan
    out = {"n": n, "mean": mean, "min": float(v.min()) if n else math.nan, "max": float(v.max()) if n else math.nan}
    if n < 2:
        return {**out, "sd": None, "cv": None, "sem": None, "t": None, "ci95": None, "pi95": None}
    sd = float(v.std(ddof=1))
    tq = float(student.ppf(0.975, n - 1))
    c = mean if centre is None else float(centre)
    sem = sd / math.sqrt(n)
    return {**out, "sd": sd, "cv": sd / abs(mean) if mean else math.nan, "sem": sem, "t": tq,
            "ci95": [c - tq * sem, c + tq * sem],
            "pi95": [mean - tq * sd * math.sqrt(1 + 1 / n), mean + tq * sd * math.sqrt(1 + 1 / n)]}


@dataclass(frozen=True)
class EnsembleResult:
    """What :func:`run_ensemble` found (``as_dict`` is ``ensemble.json``)."""

    seeds: tuple
    per_seed: dict
    failures: dict
    material: CalibrationResult | None
    at_material: dict
    message: str
    warnings: tuple = ()
    statistics: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """Every seed and the material solve converged."""
        return (self.material is not None and self.material.success and not self.failures
                and all(r.success for r in self.per_seed.values()))

    @property
    def interrupted(self) -> bool:
        return any(r.status is Status.INTERRUPTED for r in self.per_seed.values()) or (
            self.material is not None and self.material.status is Status.INTERRUPTED)


def _config(s: Settings, seeds: list[int], case: str | None) -> dict:
    return {"version": 1, "settings": s.as_dict(), "seeds": seeds, "case": case,
            "settings_sha256": settings_sha256({"settings": s.as_dict(), "seeds": seeds})}


def read_config(path: str | os.PathLike) -> tuple[Settings, list[int], str | None]:
    """The settings, seeds and case of the ensemble in ``path`` (for ``--resume``)."""
    f = Path(path) / CONFIG_FILE
    cfg = read_json_object(f, "ensemble config")
    if not isinstance(cfg.get("settings"), dict) or "seeds" not in cfg:
        raise RunDirectoryError(f"the ensemble config {str(f)!r} holds no 'settings' object and 'seeds'; it was "
                                "not written by stiffcal calibrate --seeds")
    try:
        s, seeds = settings_from_dict(cfg["settings"], str(f)), parse_seeds(cfg["seeds"])
    except (CalibError, SetupError) as exc:
        raise RunDirectoryError(f"cannot read the ensemble config {str(f)!r}: {exc}") from None
    if cfg.get("case") is not None and not isinstance(cfg["case"], str):
        raise RunDirectoryError(f"the ensemble config {str(f)!r}: case = {cfg['case']!r} must be a preset name")
    if settings_sha256({"settings": s.as_dict(), "seeds": seeds}) != cfg.get("settings_sha256"):
        raise RunDirectoryError(f"{str(f)!r} was edited after the ensemble started (its hash changed); "
                                "start a new ensemble with -o")
    return s, seeds, cfg.get("case")


def is_ensemble(path: str | os.PathLike) -> bool:
    """Whether ``path`` holds an ensemble (rather than a single run)."""
    return (Path(path) / CONFIG_FILE).exists()


#: At most this many seeds (and worker processes) in one ensemble.
MAX_SEEDS = 1000
MAX_WORKERS = 256


def check_workers(workers) -> int:
    """``workers`` as an integer from 1 to :data:`MAX_WORKERS` (numpy integers too)."""
    import numbers

    if isinstance(workers, bool) or not isinstance(workers, numbers.Integral) or not 1 <= workers <= MAX_WORKERS:
        raise CalibError(f"workers = {workers!r} must be an integer from 1 to {MAX_WORKERS} (processes)")
    return int(workers)


def _open(out: Path, cfg: dict) -> RunLock:
    """Lock the ensemble directory (created if needed), then create the ensemble or check that it
    holds this very ensemble; returns the held lock."""
    if out.exists() and not out.is_dir():
        raise RunDirectoryError(f"{str(out)!r} is an existing file; choose another -o")
    f = out / CONFIG_FILE
    if not f.exists() and RunDirectory(out).holds_run():
        raise RunDirectoryError(f"{str(out)!r} holds a single calibration, not an ensemble; choose another -o")
    missing = [p for p in (out, *out.parents) if not p.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunDirectoryError(f"cannot create the ensemble directory {str(out)!r}: {exc.strerror}") from None
    lock = RunLock(out, "ensemble")
    try:
        lock.acquire()
        _open_locked(out, cfg, f)
    except BaseException:
        lock.release()
        if not f.exists():  # refused before anything was written: leave no folder behind
            (out / LOCK_NAME).unlink(missing_ok=True)
            for p in missing:
                try:
                    p.rmdir()
                except OSError:
                    break
        raise
    return lock


def _open_locked(out: Path, cfg: dict, f: Path) -> None:
    if f.exists():
        old = read_json_object(f, "ensemble config")
        if old.get("settings_sha256") != cfg["settings_sha256"]:
            stored = old.get("settings") if isinstance(old.get("settings"), dict) else {}
            changed = sorted(k for k, v in cfg["settings"].items() if stored.get(k) != v)
            if old.get("seeds") != cfg["seeds"]:
                changed.append("seeds")
            raise RunDirectoryError(f"{str(out)!r} holds an ensemble with other settings ({', '.join(changed)} "
                                    "differ); resume it with --resume or choose another -o")
        return
    atomic_write_text(f, json.dumps(cfg, indent=2, default=str), fsync=True)


def run_ensemble(s: Settings, seeds, out: str | os.PathLike, *, workers: int = 1, sim=None,
                 case: str | None = None, progress=None, figures: bool = True, probe: bool = False) -> EnsembleResult:
    """Calibrate ``s`` on one packing per seed in ``out/seed-K``, then solve for the material (module doc).

    Parameters
    ----------
    s : Settings
        The calibration of every seed (its ``seed`` is replaced); a generated specimen (no
        ``packing``).
    seeds : str, list or int
        :func:`parse_seeds`; at least two.
    out : path-like
        The ensemble directory (created, or resumed if it holds this ensemble).
    workers : int
        Processes; 1 runs here. The numbers do not depend on it.
    sim : Simulator, optional
        The simulator instance (default: ``s.simulator`` from the registry); worker processes
        always look ``s.simulator`` up by name.
    case : str or None
    progress : callable, optional
        ``progress(stage, done, total)``.
    figures : bool
        Draw each seed's ``convergence.png`` and ``stress_strain.png`` (0.7 s a seed).
    probe : bool
        Measure the material answer's Jacobian by central differences of the mean response
        (:func:`calib.sensitivity.probe_jacobian`, on the surrogate when there is one).

    Raises
    ------
    CalibError, SimulatorError
        Bad settings (checked before anything is created). KeyboardInterrupt leaves every seed
        resumable.
    """
    from simulators.registry import get_simulator

    from .calibrate import check_settings

    if s.packing:
        raise CalibError("seeds generate one packing each; a packing file is one packing: drop --packing "
                         "(or calibrate it alone without --seeds)")
    seeds = parse_seeds(seeds)
    if len(seeds) < 2:
        raise CalibError(f"an ensemble needs at least 2 seeds, got {seeds}")
    workers = check_workers(workers)
    simulator = sim if sim is not None else get_simulator(s.simulator)
    check_settings(s.replace(seed=seeds[0]), simulator)
    out = Path(out)
    lock = _open(out, _config(s, seeds, case))
    try:
        return _run_locked(s, seeds, out, workers, sim, simulator, case, progress, figures, probe)
    finally:
        lock.release()


def _run_locked(s, seeds, out, workers, sim, simulator, case, progress, figures, probe) -> EnsembleResult:
    pool = Pool(workers, sim)
    tick = (lambda stage: (lambda k, n: progress(stage, k, n))) if progress else (lambda stage: None)
    try:
        jobs = [SeedJob(s.replace(seed=k).as_dict(), str(out / f"seed-{k}"), case, figures) for k in seeds]
        if progress:
            progress("ensemble: seeds", 0, len(jobs))
        got = pool.map(calibrate_seed, jobs, tick("ensemble: seeds"))
        for k, r in zip(seeds, got):  # a seed refused as bad input (a tampered run directory) is bad input
            if isinstance(r, (CalibError, SetupError)):
                raise CalibError(f"seed {k} ({str(out / f'seed-{k}')!r}): {r}") from r
        per_seed = {k: r for k, r in zip(seeds, got) if not isinstance(r, BaseException)}
        failures = {k: f"{type(r).__name__}: {r}" for k, r in zip(seeds, got) if isinstance(r, BaseException)}
        if any(r.status is Status.INTERRUPTED for r in per_seed.values()):
            return EnsembleResult(tuple(seeds), per_seed, failures, None, {},
                                  f"interrupted; continue with stiffcal calibrate --resume {out}")
        ok = [k for k in seeds if k in per_seed and per_seed[k].success]
        stats = {q: interval([f(per_seed[k].x) for k in ok]) for q, f in
                 (("kn", lambda x: x["kn"]), ("ks", lambda x: x["ks"]), ("ratio", lambda x: x["ks"] / x["kn"]))}
        flags = _seed_warnings(seeds, per_seed, failures, ok)
        if len(ok) < 2:
            return EnsembleResult(tuple(seeds), per_seed, failures, None, {}, f"only {len(ok)} seed(s) converged: "
                                  "no ensemble statistics or material solve", tuple(flags), stats)
        material, at, more = _solve_material(s, ok, per_seed, pool, out, simulator, tick, progress, probe)
    except KeyboardInterrupt:
        pool.close(cancel=True)
        raise
    finally:
        pool.close()
    for q in ("kn", "ks"):
        stats[q]["material_ci95"] = interval([per_seed[k].x[q] for k in ok], centre=material.x[q])["ci95"]
    msg = (f"{len(ok)} of {len(seeds)} seeds converged; material solve: {material.message}")
    return EnsembleResult(tuple(seeds), per_seed, failures, material, at, msg, tuple(flags + more), stats)


def _seed_warnings(seeds, per_seed, failures, ok) -> list[dict]:
    out = []
    left = [k for k in seeds if k not in ok]
    if left:
        why = "; ".join(f"seed {k}: {failures[k] if k in failures else per_seed[k].message}" for k in left)
        out.append({"code": "seeds_left_out", "message": f"{len(left)} seed(s) did not converge and are left out "
                    f"of the statistics and the material solve ({why})"})
    codes: dict = {}
    for k, r in per_seed.items():
        for w in r.warnings:
            codes.setdefault(w["code"], []).append(k)
    for c, ks in codes.items():
        out.append({"code": f"seed_{c}", "message": f"seeds {', '.join(map(str, ks))} warned {c!r} (see their "
                    "result.json)", "seeds": ks})
    return out


def _solve_material(s: Settings, ok: list[int], per_seed: dict, pool: Pool, out: Path, simulator, tick, progress,
                    probe: bool = False):
    """The material solve: the method on the mean response of the seeds ``ok``, from the mean answer."""
    from simulators.errors import RunError, SimulatorError

    from .twostage import surrogate_options, two_stage

    target = make_target(s)
    rds, hists = {}, {}
    for k in ok:
        rd = RunDirectory(out / "ensemble" / f"seed-{k}")
        if not rd.holds_run():
            rd.create(s.replace(seed=k).as_dict())
        rds[k], hists[k] = rd, rd.read_history()
    pk = {k: str(out / f"seed-{k}" / "packing.npz") if s.mode == "retest" else None for k in ok}

    def jobs(engine: str, options) -> dict:
        return {k: PointJob(s.replace(seed=k).as_dict(), pk[k], engine, options(k), 0.0, 0.0) for k in ok}

    judge = EnsembleEvaluator(simulator.name, jobs(simulator.name, lambda k: dict(s.options)), pool, target,
                              hists, rds)
    k0 = (float(np.mean([per_seed[k].x["kn"] for k in ok])), float(np.mean([per_seed[k].x["ks"] for k in ok])))
    init = [per_seed[k].initial for k in ok]
    guess = {"kn": k0[0], "ks": k0[1], "estimate": f"mean of the answers of seeds {ok}",
             "radius": float(np.mean([g["radius"] for g in init])),
             "contact_density": float(np.mean([g["contact_density"] for g in init])),
             "convention": init[0].get("convention")}
    prep = Prepared(target=target, spec=make_spec(s, *k0), test=make_test_params(s), packing=None, guess=guess)
    method = METHODS[s.method]
    sur, _ = choose_surrogate(s, simulator)
    calls = {"n": 0}

    def counted(ev_fn):
        def f(kn, ks):
            calls["n"] += 1
            if progress:
                progress("ensemble: material solve", min(calls["n"], s.max_evals), s.max_evals)
            return ev_fn(kn, ks)
        return f

    flags = []
    try:
        if sur is None:
            res = method.run(counted(judge), k0, s, prep)
        else:
            from simulators.io import load_packing

            surrogate = EnsembleEvaluator(sur.name, jobs(sur.name, lambda k: surrogate_options(sur.name, load_packing(pk[k]))),
                                          pool, target, hists, rds)
            res = two_stage(counted(judge), surrogate, k0, s, prep, method)
            if res.surrogate.get("fallback"):
                flags.append({"code": "surrogate_fallback", "message": "the material solve fell back to the direct "
                              f"method: {res.surrogate['fallback']}"})
    except (RunError, SimulatorError) as exc:
        raise RunError(f"the material solve failed: {exc}") from exc
    res = replace(res, mode=s.mode, initial=guess)
    if probe:
        from .sensitivity import probe_jacobian

        on = surrogate if sur is not None else judge
        res = replace(res, jacobian=probe_jacobian(on, res.x, target, engine=f"the mean of {on.engine} over the seeds"))
    judge(res.x["kn"], res.x["ks"])  # read back from the cache: the per-seed E*, nu* at the answer
    at_seeds = {k: {"E": e.E, "nu": e.nu, "nu_direct": e.nu_direct} for k, e in judge.last.items()}
    at = {"per_seed": at_seeds, "E": interval([v["E"] for v in at_seeds.values()]),
          "nu": interval([v["nu"] for v in at_seeds.values()]),
          "nu_direct": interval([v["nu_direct"] for v in at_seeds.values()])}
    for code, evs in judge.fallbacks.items():
        flags.append({"code": code, "message": f"{len(evs)} per-seed evaluation(s) of the material solve fell back "
                      f"({code}; seeds {sorted({k for k, _ in evs})})"})
    if not res.success:
        flags.append({"code": "material_not_converged", "message": f"the material solve did not converge: {res.message}"})
    return res, at, flags
