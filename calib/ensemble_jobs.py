"""The work of an ensemble (:mod:`calib.ensemble`) as picklable jobs, and the mean-response evaluator.

A job is a frozen dataclass handed to a module-level function, so that it runs the same in this
process (``workers == 1``) and in a spawned worker (:class:`Pool`): the per-seed results do not
depend on where they were computed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from .calibrate import run_calibration
from .errors import CalibError
from .evaluate import DemEvaluator
from .problem import make_spec, make_target, make_test_params
from .result import CalibrationResult, Evaluation, Status
from .rundir import RunDirectory
from .settings import Settings


@dataclass(frozen=True)
class SeedJob:
    """Calibrate one seed into its own run directory (picklable; runs in a worker)."""

    settings: dict
    path: str
    case: str | None = None
    figures: bool = True


def calibrate_seed(job: SeedJob, sim=None) -> CalibrationResult:
    """:func:`run_calibration` of one seed in ``job.path`` and its result files; returns the result."""
    from simulators.registry import get_simulator

    from .runfiles import write_run_files

    s = Settings(**job.settings)
    rd = RunDirectory(job.path, ensemble_member=True)  # the ensemble's process holds the ensemble's lock
    try:
        res, last = run_calibration(s, sim if sim is not None else get_simulator(s.simulator), rd, case=job.case)
        if res.status is not Status.INTERRUPTED:
            write_run_files(rd, res, last, s, job.case, figures=job.figures)
    finally:
        rd.release()  # a worker process goes on to other seeds
    return res


@dataclass(frozen=True)
class PointJob:
    """One seed's tests at (kn, ks) through ``engine`` for the material solve (picklable)."""

    settings: dict
    packing: str | None
    engine: str
    options: dict
    kn: float
    ks: float


_PACKINGS: dict = {}


def _packing(path: str):
    from simulators.io import load_packing

    if path not in _PACKINGS:
        _PACKINGS[path] = load_packing(path)
    return _PACKINGS[path]


def evaluate_point(job: PointJob, sim=None) -> tuple[Evaluation, list[str], float]:
    """The :class:`Evaluation` of ``job``, the codes of the engine fallbacks it took, and the lateral
    ratio ``-deps_lat/deps_ax`` of its constant-stress test (the signed 2D nu2 or 3D nu)."""
    from simulators.diagnostics import fallback_warnings
    from simulators.registry import get_simulator

    s = Settings(**job.settings)
    eng = sim if sim is not None and sim.name == job.engine else get_simulator(job.engine)
    seen: list = []
    ev = DemEvaluator(simulator=eng, target=make_target(s), mode=s.mode,
                      test=make_test_params(s).replace(options=dict(job.options)),
                      packing=_packing(job.packing) if job.packing else None,
                      spec=make_spec(s, 1.0, 1.0), on_result=lambda e, r, c: seen.append(r))
    out = ev(job.kn, job.ks)
    lateral = next((r.constant.lateral_ratio for r in seen if r is not None), float("nan"))
    return out, [d.code for r in seen if r is not None for d in fallback_warnings(r)], float(lateral)


class Pool:
    """Runs jobs here (``workers == 1``) or in spawned worker processes, results in job order."""

    def __init__(self, workers: int, sim=None):
        if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
            raise CalibError(f"workers = {workers!r} must be an integer >= 1")
        self.sim, self.ex = sim, None
        if workers > 1:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            from .studies.runner import _init_worker

            self.ex = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                          initializer=_init_worker)

    def map(self, fn: Callable, jobs: list, on_done: Callable | None = None) -> list:
        """``[fn(job) for job in jobs]``, each an exception instance if it raised (not KeyboardInterrupt)."""
        out = []
        if self.ex is None:
            for k, job in enumerate(jobs):
                try:
                    out.append(fn(job, self.sim))
                except Exception as exc:  # a seed that fails is data; an interrupt is not caught
                    out.append(exc)
                if on_done:
                    on_done(k + 1, len(jobs))
            return out
        futures = [self.ex.submit(fn, job) for job in jobs]
        from concurrent.futures import as_completed

        done = 0
        for _ in as_completed(futures):
            done += 1
            if on_done:
                on_done(done, len(jobs))
        for f in futures:
            exc = f.exception()
            out.append(exc if exc is not None else f.result())
        return out

    def close(self, cancel: bool = False) -> None:
        if self.ex is None:
            return
        if cancel:  # an interrupt: stop the workers now (their files are whole or resumable)
            self.ex.shutdown(wait=False, cancel_futures=True)
            for p in list(getattr(self.ex, "_processes", {}).values()):
                p.terminate()
        else:
            self.ex.shutdown(wait=True)
        self.ex = None


class EnsembleEvaluator:
    """``(kn, ks) -> Evaluation`` whose E*, nu* are the means over the seeds' packings through ``engine``.

    Per-seed evaluations are cached (and appended to ``DIR/ensemble/seed-K/history.csv``);
    ``last`` holds the per-seed evaluations of the latest point.
    """

    def __init__(self, engine: str, jobs: dict, pool: Pool, target, histories: dict, rundirs: dict):
        self.engine, self.jobs, self.pool, self.target = engine, jobs, pool, target
        self.cache = {k: {(h.kn, h.ks): h for h in rows if h.engine == engine} for k, rows in histories.items()}
        self.rundirs, self.count, self.last, self.fallbacks = rundirs, 0, {}, {}

    def __call__(self, kn: float, ks: float) -> Evaluation:
        key = (float(kn), float(ks))
        todo = [k for k in self.jobs if key not in self.cache[k]]
        got = self.pool.map(evaluate_point, [replace(self.jobs[k], kn=key[0], ks=key[1]) for k in todo])
        for k, r in zip(todo, got):
            if isinstance(r, BaseException):
                raise r
            ev, codes, _ = r
            self.cache[k][key] = ev
            self.rundirs[k].append(ev)
            for c in codes:
                self.fallbacks.setdefault(c, []).append((k, ev))
        evs = {k: self.cache[k][key] for k in self.jobs}
        self.last = evs
        E = float(np.mean([e.E for e in evs.values()]))
        nu = float(np.mean([e.nu for e in evs.values()]))
        eE, enu, L = self.target.errors(E, nu)
        idx = self.count
        self.count += 1
        return Evaluation(index=idx, kn=key[0], ks=key[1], E=E, nu=nu,
                          nu_direct=float(np.mean([e.nu_direct for e in evs.values()])), E_error=eE, nu_error=enu,
                          error=L, seconds=float(sum(e.seconds for e in evs.values())),
                          porosity=float(np.mean([e.porosity for e in evs.values()])),
                          coordination=float(np.mean([e.coordination for e in evs.values()])),
                          contacts=int(round(np.mean([e.contacts for e in evs.values()]))), engine=self.engine)
