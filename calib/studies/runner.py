"""Independent study jobs in parallel worker processes.

Each job is a picklable value handed to a module-level function. With ``workers == 1`` the jobs
run in this process, in order; otherwise in a ``ProcessPoolExecutor`` of ``workers`` *spawned*
processes (a fresh interpreter each: no forked numba thread pools), each limited to one numba
thread so ``N`` workers use ``N`` cores. Results are handed to ``on_result`` as each job
finishes, so the caller can write them at once. A job that raises does not stop the others: its
failure is returned (``(job, "ErrorType: message")``) and a rerun retries it.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Callable, Sequence

log = logging.getLogger(__name__)


def _init_worker() -> None:
    """Worker set-up: one numba thread per worker process."""
    os.environ["NUMBA_NUM_THREADS"] = "1"
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def run_jobs(fn: Callable[[Any], Any], jobs: Sequence[Any], workers: int,
             on_result: Callable[[Any, Any, int], None]) -> list[tuple[Any, str]]:
    """Run ``fn(job)`` for every job; call ``on_result(job, result, k)`` as each finishes.

    Parameters
    ----------
    fn : callable
        A module-level function (it is pickled by reference for the workers).
    jobs : sequence
        Picklable job descriptions.
    workers : int
        Number of processes, >= 1 (1: run here, in order).
    on_result : callable
        Called in this process with the job, its result and the count of finished jobs.

    Returns
    -------
    failures : list of (job, message)
        Jobs that raised, with ``"ErrorType: message"``.
    """
    from ..errors import UsageError

    if not isinstance(workers, int) or workers < 1:
        raise UsageError(f"--workers = {workers!r} must be an integer >= 1")
    failures: list[tuple[Any, str]] = []
    done = 0
    if workers == 1 or len(jobs) <= 1:
        for job in jobs:
            try:
                res = fn(job)
            except KeyboardInterrupt:
                raise
            except Exception as exc:  # a failed point is data; the rest of the study goes on
                failures.append((job, f"{type(exc).__name__}: {exc}"))
                log.warning("job %r failed: %s", job, exc)
                continue
            done += 1
            on_result(job, res, done)
        return failures
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx,
                             initializer=_init_worker) as ex:
        futures = {ex.submit(fn, job): job for job in jobs}
        try:
            for fut in as_completed(futures):
                job = futures[fut]
                try:
                    res = fut.result()
                except Exception as exc:
                    failures.append((job, f"{type(exc).__name__}: {exc}"))
                    log.warning("job %r failed: %s", job, exc)
                    continue
                done += 1
                on_result(job, res, done)
        except KeyboardInterrupt:
            for f in futures:
                f.cancel()
            raise
    return failures
